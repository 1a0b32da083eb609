//! Golden-image comparison: a per-pixel tolerance and a bound on the share of pixels beyond it.
//! `UPDATE_GOLDEN=1` rewrites the goldens; a failure writes the actual image and a difference
//! image under `target/golden-failures/`.

use std::path::{Path, PathBuf};

/// How close a rendering must be to its golden.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Largest per-channel difference (0..255) a pixel may have and still count as equal.
    pub per_pixel: u8,
    /// Largest share of pixels (0..1) allowed to differ by more than `per_pixel`.
    pub share: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            per_pixel: 12,
            share: 0.002,
        }
    }
}

/// Share of pixels differing by more than the tolerance, and the difference image.
pub fn difference(
    a: &image::RgbaImage,
    b: &image::RgbaImage,
    per_pixel: u8,
) -> (f64, image::RgbaImage) {
    let mut diff = image::RgbaImage::new(a.width(), a.height());
    let mut differing = 0usize;
    for (x, y, pa) in a.enumerate_pixels() {
        let pb = b.get_pixel(x, y);
        let worst = (0..3).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
        if worst > per_pixel {
            differing += 1;
            diff.put_pixel(x, y, image::Rgba([255, 0, 255, 255]));
        } else {
            let g = pa[1] / 3;
            diff.put_pixel(x, y, image::Rgba([g, g, g, 255]));
        }
    }
    (
        differing as f64 / (a.width() as f64 * a.height() as f64).max(1.0),
        diff,
    )
}

fn screenshots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("screenshots")
}

/// Compares `actual` with `screenshots/NAME.png`; panics with the figures when they differ.
pub fn check(name: &str, actual: &image::RgbaImage, tolerance: Tolerance) {
    let golden_path = screenshots().join(format!("{name}.png"));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        actual.save(&golden_path).unwrap();
        eprintln!("golden {} rewritten", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "missing golden {} ({e}); run with UPDATE_GOLDEN=1 to create it",
                golden_path.display()
            )
        })
        .to_rgba8();
    let failures = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden-failures");
    if golden.dimensions() != actual.dimensions() {
        std::fs::create_dir_all(&failures).unwrap();
        actual
            .save(failures.join(format!("{name}.actual.png")))
            .unwrap();
        panic!(
            "{name}: rendered {:?}, golden is {:?}",
            actual.dimensions(),
            golden.dimensions()
        );
    }
    let (share, diff) = difference(actual, &golden, tolerance.per_pixel);
    if share > tolerance.share {
        std::fs::create_dir_all(&failures).unwrap();
        actual
            .save(failures.join(format!("{name}.actual.png")))
            .unwrap();
        diff.save(failures.join(format!("{name}.diff.png")))
            .unwrap();
        panic!(
            "{name}: {:.3}% of pixels differ by more than {} (allowed {:.3}%); see {}",
            share * 100.0,
            tolerance.per_pixel,
            tolerance.share * 100.0,
            failures.display()
        );
    }
}
