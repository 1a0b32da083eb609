//! Externally computed frame features, such as WavLM-Large's 1024-d hidden states, which the
//! paper concatenates to the acoustic features (1133 = 40 + 64 + 4 + 1024 + 1). No WavLM runs
//! here: it is computed elsewhere (for example with the Hugging Face `microsoft/wavlm-large`
//! model, 50 frames/s) and saved as a 2-D `.npy` array or an HDF5 dataset, which this module
//! reads and resamples to the motion frame rate.

use super::SpeechError;
use std::path::Path;

/// A `frames x dim` feature matrix at a known frame rate.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalFeatures {
    /// Frames per second of the rows.
    pub fps: f64,
    /// Columns.
    pub dim: usize,
    /// Row-major values.
    pub data: Vec<f32>,
}

fn data_error(file: &Path, message: impl Into<String>) -> SpeechError {
    SpeechError::Data {
        file: file.display().to_string(),
        line: 0,
        message: message.into(),
    }
}

/// Parses a NumPy `.npy` file holding a 2-D little-endian float32 or float64 array in C order.
pub fn parse_npy(bytes: &[u8], file: &Path) -> Result<(usize, usize, Vec<f32>), SpeechError> {
    let bad = |m: String| data_error(file, m);
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(format!(".npy format version {v} is not supported"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("truncated .npy header".into()))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest)
    };
    let descr = field("descr").ok_or_else(|| bad("no descr in the .npy header".into()))?;
    let width = if descr.starts_with("'<f4'") {
        4
    } else if descr.starts_with("'<f8'") {
        8
    } else {
        let d: String = descr.chars().take_while(|&c| c != ',').collect();
        return Err(bad(format!(
            "dtype {d}, expected little-endian float32 '<f4' or float64 '<f8'"
        )));
    };
    if field("fortran_order").is_some_and(|f| f.starts_with("True")) {
        return Err(bad(
            "Fortran-ordered arrays are not supported; save with C order".into(),
        ));
    }
    let shape = field("shape").ok_or_else(|| bad("no shape in the .npy header".into()))?;
    let inner = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad(format!("unreadable shape {shape}")))?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse()
                .map_err(|_| bad(format!("unreadable shape ({inner})")))
        })
        .collect::<Result<_, _>>()?;
    let [rows, cols] = dims[..] else {
        return Err(bad(format!("shape ({inner}): expected frames x features")));
    };
    let body = &bytes[start + header_len..];
    if body.len() != rows * cols * width {
        return Err(bad(format!(
            "{} data bytes for shape ({rows}, {cols}), expected {}",
            body.len(),
            rows * cols * width
        )));
    }
    let data: Vec<f32> = if width == 4 {
        body.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    } else {
        body.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f32)
            .collect()
    };
    Ok((rows, cols, data))
}

/// Reads a 2-D feature array from `.npy`, or from HDF5 (`.h5`, `.hdf5`) at `dataset` (default
/// `features`), with rows at `fps` frames per second. Non-finite values are refused.
pub fn read_external_features(
    path: &Path,
    fps: f64,
    dataset: Option<&str>,
) -> Result<ExternalFeatures, SpeechError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    let (rows, cols, data) = match ext.as_str() {
        "npy" => {
            let bytes = std::fs::read(path).map_err(|e| data_error(path, e.to_string()))?;
            parse_npy(&bytes, path)?
        }
        "h5" | "hdf5" => {
            let name = dataset.unwrap_or("features");
            crate::sandbox::trial_read(path, || read_hdf5_features(path, name).map(drop))?;
            read_hdf5_features(path, name)?
        }
        other => {
            return Err(data_error(
                path,
                format!("unsupported extension {other:?}: expected .npy, .h5 or .hdf5"),
            ));
        }
    };
    if rows == 0 || cols == 0 {
        return Err(data_error(path, format!("empty array ({rows} x {cols})")));
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(data_error(
            path,
            format!(
                "non-finite value at frame {}, feature {}",
                i / cols,
                i % cols
            ),
        ));
    }
    if !fps.is_finite() || fps <= 0.0 {
        return Err(data_error(path, format!("frame rate {fps}")));
    }
    Ok(ExternalFeatures {
        fps,
        dim: cols,
        data,
    })
}

/// The 2-D `f32` dataset `name` of an HDF5 file, as rows, columns and data.
fn read_hdf5_features(path: &Path, name: &str) -> Result<(usize, usize, Vec<f32>), SpeechError> {
    let h5 = |e: hdf5::Error| data_error(path, e.to_string());
    let file = crate::io::open_hdf5(path).map_err(h5)?;
    if !file.link_exists(name) {
        return Err(data_error(path, format!("no dataset {name:?}")));
    }
    let ds = file.dataset(name).map_err(h5)?;
    let shape = ds.shape();
    let [rows, cols] = shape[..] else {
        return Err(data_error(
            path,
            format!("dataset {name:?} has shape {shape:?}, expected frames x features"),
        ));
    };
    Ok((rows, cols, ds.read_raw::<f32>().map_err(h5)?))
}

impl ExternalFeatures {
    /// Rows.
    pub fn frames(&self) -> usize {
        self.data.len() / self.dim.max(1)
    }

    /// The features at `fps` over `frames` frames, linearly interpolated at frame centres
    /// (held at the ends).
    pub fn resample(&self, fps: f64, frames: usize) -> Vec<Vec<f32>> {
        let n = self.frames();
        (0..frames)
            .map(|k| {
                let t = (k as f64 + 0.5) / fps * self.fps - 0.5;
                let t = t.clamp(0.0, (n - 1) as f64);
                let (i, frac) = (t.floor() as usize, (t - t.floor()) as f32);
                let j = (i + 1).min(n - 1);
                (0..self.dim)
                    .map(|c| {
                        let (a, b) = (self.data[i * self.dim + c], self.data[j * self.dim + c]);
                        a + (b - a) * frac
                    })
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, body: &[u8]) -> Vec<u8> {
        let mut header =
            format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header.as_bytes());
        out.extend(body);
        out
    }

    #[test]
    fn npy_float32_and_float64_and_bad_files() {
        let p = Path::new("w.npy");
        let body: Vec<u8> = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let (r, c, d) = parse_npy(&npy("<f4", "(3, 2)", &body), p).unwrap();
        assert_eq!((r, c), (3, 2));
        assert_eq!(d, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let body64: Vec<u8> = [0.5f64, -1.5]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert_eq!(
            parse_npy(&npy("<f8", "(1, 2)", &body64), p).unwrap().2,
            [0.5, -1.5]
        );
        let e = |b: Vec<u8>| parse_npy(&b, p).unwrap_err().to_string();
        assert!(e(npy("<i8", "(1, 1)", &[0; 8])).contains("expected little-endian float32"));
        assert!(e(npy("<f4", "(6,)", &body)).contains("expected frames x features"));
        assert!(e(npy("<f4", "(4, 2)", &body)).contains("expected 32"));
        assert!(e(b"PK\x03\x04 not numpy".to_vec()).contains("not a .npy file"));
    }

    #[test]
    fn hdf5_and_npy_files_load_and_resample_from_50_to_30_fps() {
        let dir = tempfile::tempdir().unwrap();
        // A ramp over 100 frames at 50 fps (2 s): feature 0 is the time in seconds.
        let values: Vec<f32> = (0..100)
            .flat_map(|i| [(i as f32 + 0.5) / 50.0, 1.0])
            .collect();
        let npy_path = dir.path().join("wavlm.npy");
        let body: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&npy_path, npy("<f4", "(100, 2)", &body)).unwrap();
        let h5_path = dir.path().join("wavlm.h5");
        {
            let f = hdf5::File::create(&h5_path).unwrap();
            f.new_dataset::<f32>()
                .shape((100, 2))
                .create("features")
                .unwrap()
                .write_raw(&values)
                .unwrap();
        }
        for path in [&npy_path, &h5_path] {
            let f = read_external_features(path, 50.0, None).unwrap();
            assert_eq!((f.frames(), f.dim), (100, 2));
            let r = f.resample(30.0, 60);
            for (k, row) in r.iter().enumerate() {
                let t = (k as f32 + 0.5) / 30.0;
                let expected = t.clamp(0.01, 1.99);
                assert!(
                    (row[0] - expected).abs() < 1e-5,
                    "frame {k}: {} vs {t}",
                    row[0]
                );
                assert_eq!(row[1], 1.0);
            }
        }
        let e = read_external_features(&h5_path, 50.0, Some("wavlm"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no dataset \"wavlm\""), "{e}");
        let e = read_external_features(&dir.path().join("x.pt"), 50.0, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected .npy, .h5 or .hdf5"), "{e}");
    }
}
