//! The Frechet Gesture Distance (FGD) of BEAT and GENEA: the Frechet distance between two sets
//! of motion windows, each summarised by the mean and covariance of its latent codes. The
//! encoder here is a linear autoencoder fitted on training windows (its optimum is the
//! principal subspace, so it is fitted in closed form), not the convolutional autoencoder of
//! those benchmarks: distances are comparable within this project, not with published FGDs.

use faer::{Mat, Side};

/// A multivariate Gaussian fitted to feature vectors: mean and (unbiased) covariance.
#[derive(Debug, Clone)]
pub struct Gaussian {
    /// Mean of the rows.
    pub mean: Vec<f64>,
    /// Covariance of the rows (n - 1 in the denominator).
    pub covariance: Mat<f64>,
}

impl Gaussian {
    /// Fits rows of equal length; `None` for fewer than two rows or rows of different lengths.
    pub fn fit(rows: &[Vec<f64>]) -> Option<Gaussian> {
        let d = rows.first()?.len();
        if rows.len() < 2 || rows.iter().any(|r| r.len() != d) {
            return None;
        }
        let n = rows.len() as f64;
        let mut mean = vec![0.0; d];
        for r in rows {
            for (m, x) in mean.iter_mut().zip(r) {
                *m += x / n;
            }
        }
        let centred = Mat::from_fn(rows.len(), d, |i, j| rows[i][j] - mean[j]);
        let product = centred.transpose() * &centred;
        let covariance = Mat::from_fn(d, d, |i, j| product[(i, j)] / (n - 1.0));
        Some(Gaussian { mean, covariance })
    }
}

/// The principal square root of a symmetric positive semi-definite matrix (negative
/// eigenvalues from rounding are taken as zero); `None` if the eigensolver fails.
fn sqrt_psd(a: &Mat<f64>) -> Option<Mat<f64>> {
    let evd = a.self_adjoint_eigen(Side::Lower).ok()?;
    let (u, s) = (evd.U(), evd.S().column_vector());
    let scaled = Mat::from_fn(u.nrows(), u.ncols(), |i, j| {
        u[(i, j)] * s[j].max(0.0).sqrt()
    });
    Some(&scaled * u.transpose())
}

/// The squared Frechet (2-Wasserstein) distance between two Gaussians:
/// |mu_a - mu_b|^2 + tr(S_a + S_b - 2 (S_a^1/2 S_b S_a^1/2)^1/2). `None` when the dimensions
/// differ or the eigensolver fails.
pub fn frechet_distance(a: &Gaussian, b: &Gaussian) -> Option<f64> {
    let d = a.mean.len();
    if b.mean.len() != d || a.covariance.nrows() != d || b.covariance.nrows() != d {
        return None;
    }
    let mean_term: f64 = a
        .mean
        .iter()
        .zip(&b.mean)
        .map(|(x, y)| (x - y).powi(2))
        .sum();
    let root_a = sqrt_psd(&a.covariance)?;
    let inner = &root_a * &b.covariance * &root_a;
    let symmetric = Mat::from_fn(d, d, |i, j| 0.5 * (inner[(i, j)] + inner[(j, i)]));
    let cross = sqrt_psd(&symmetric)?;
    let trace = |m: &Mat<f64>| (0..d).map(|i| m[(i, i)]).sum::<f64>();
    Some((mean_term + trace(&a.covariance) + trace(&b.covariance) - 2.0 * trace(&cross)).max(0.0))
}

/// A linear motion autoencoder: windows (flattened normalised rows) are centred and projected
/// on the leading principal directions of the training windows.
#[derive(Debug, Clone)]
pub struct LinearEncoder {
    mean: Vec<f64>,
    /// `latent` x `input` projection, rows of unit length.
    axes: Mat<f64>,
}

impl LinearEncoder {
    /// Fits `latent` principal directions to training windows of equal length (through the
    /// windows' Gram matrix, so its cost grows with the number of windows, not their length).
    /// `None` for fewer windows than `latent + 1`, unequal lengths or a failed eigensolver.
    pub fn fit(windows: &[Vec<f32>], latent: usize) -> Option<LinearEncoder> {
        let d = windows.first()?.len();
        let n = windows.len();
        if n <= latent || latent == 0 || windows.iter().any(|w| w.len() != d) {
            return None;
        }
        let mut mean = vec![0.0; d];
        for w in windows {
            for (m, &x) in mean.iter_mut().zip(w) {
                *m += x as f64 / n as f64;
            }
        }
        let centred = Mat::from_fn(n, d, |i, j| windows[i][j] as f64 - mean[j]);
        let gram = &centred * centred.transpose();
        let evd = gram.self_adjoint_eigen(Side::Lower).ok()?;
        let (u, s) = (evd.U(), evd.S().column_vector());
        // Eigenvalues ascend: the last `latent` are the leading directions.
        let top: Vec<usize> = (n - latent..n).rev().collect();
        let weights = Mat::from_fn(latent, n, |k, i| {
            u[(i, top[k])] / s[top[k]].max(1e-12).sqrt()
        });
        let axes = &weights * &centred;
        Some(LinearEncoder { mean, axes })
    }

    /// Latent width.
    pub fn latent(&self) -> usize {
        self.axes.nrows()
    }

    /// The latent code of one window (of the training windows' length; a shorter or longer
    /// one is read up to the shorter of the two).
    pub fn encode(&self, window: &[f32]) -> Vec<f64> {
        (0..self.axes.nrows())
            .map(|k| {
                window
                    .iter()
                    .zip(&self.mean)
                    .enumerate()
                    .map(|(j, (&x, m))| (x as f64 - m) * self.axes[(k, j)])
                    .sum()
            })
            .collect()
    }

    /// FGD between two sets of windows: the Frechet distance of their latent Gaussians.
    pub fn fgd(&self, a: &[Vec<f32>], b: &[Vec<f32>]) -> Option<f64> {
        let code =
            |set: &[Vec<f32>]| -> Vec<Vec<f64>> { set.iter().map(|w| self.encode(w)).collect() };
        frechet_distance(&Gaussian::fit(&code(a))?, &Gaussian::fit(&code(b))?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine_core::rng::Rng;

    fn gaussian(mean: Vec<f64>, covariance: Vec<Vec<f64>>) -> Gaussian {
        let d = mean.len();
        Gaussian {
            mean,
            covariance: Mat::from_fn(d, d, |i, j| covariance[i][j]),
        }
    }

    #[test]
    fn the_distance_of_diagonal_gaussians_is_the_closed_form() {
        // Commuting covariances: |mu_a - mu_b|^2 + sum (sigma_a - sigma_b)^2.
        let a = gaussian(
            vec![1.0, -2.0, 0.5],
            vec![
                vec![4.0, 0.0, 0.0],
                vec![0.0, 1.0, 0.0],
                vec![0.0, 0.0, 9.0],
            ],
        );
        let b = gaussian(
            vec![0.0, 1.0, 0.5],
            vec![
                vec![1.0, 0.0, 0.0],
                vec![0.0, 1.0, 0.0],
                vec![0.0, 0.0, 0.25],
            ],
        );
        let expected = (1.0 + 9.0) + ((2.0f64 - 1.0).powi(2) + 0.0 + (3.0f64 - 0.5).powi(2));
        let got = frechet_distance(&a, &b).unwrap();
        assert!((got - expected).abs() < 1e-9, "{got} vs {expected}");
        assert!(frechet_distance(&a, &a).unwrap().abs() < 1e-9);
    }

    #[test]
    fn the_distance_of_rotated_gaussians_does_not_depend_on_the_rotation() {
        // Rotating both Gaussians by the same 30 degrees leaves the distance as it was; the
        // second covariance is then not diagonal in the first's axes, which the closed form of
        // the diagonal case would get wrong if the square root were taken element-wise.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let rotate = |m: [[f64; 2]; 2]| -> Vec<Vec<f64>> {
            let r = [[c, -s], [s, c]];
            let mut out = vec![vec![0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    for k in 0..2 {
                        for l in 0..2 {
                            out[i][j] += r[i][k] * m[k][l] * r[j][l];
                        }
                    }
                }
            }
            out
        };
        let a = gaussian(vec![0.0, 0.0], rotate([[4.0, 0.0], [0.0, 1.0]]));
        let b = gaussian(vec![0.0, 0.0], vec![vec![1.0, 0.0], vec![0.0, 1.0]]);
        // b is isotropic, so the rotation does not matter: (2 - 1)^2 + (1 - 1)^2.
        let got = frechet_distance(&a, &b).unwrap();
        assert!((got - 1.0).abs() < 1e-9, "{got}");
        let element_wise: f64 = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| {
                (a.covariance[(i, j)].abs().sqrt() - b.covariance[(i, j)].abs().sqrt()).powi(2)
            })
            .sum();
        assert!(
            (element_wise - 1.0).abs() > 0.05,
            "the test would not tell the two apart"
        );
    }

    #[test]
    fn fitted_samples_approach_the_closed_form() {
        let mut rng = Rng::new(5);
        let normal = |rng: &mut Rng| -> f64 {
            // Irwin-Hall: the sum of 12 uniforms minus 6 has mean 0 and variance 1.
            (0..12)
                .map(|_| rng.below(1_000_000) as f64 / 1e6)
                .sum::<f64>()
                - 6.0
        };
        let a: Vec<Vec<f64>> = (0..4000)
            .map(|_| vec![normal(&mut rng), 2.0 * normal(&mut rng)])
            .collect();
        let b: Vec<Vec<f64>> = (0..4000)
            .map(|_| vec![1.0 + normal(&mut rng), normal(&mut rng)])
            .collect();
        let got =
            frechet_distance(&Gaussian::fit(&a).unwrap(), &Gaussian::fit(&b).unwrap()).unwrap();
        // 1 (means) + (1 - 1)^2 + (2 - 1)^2.
        assert!((got - 2.0).abs() < 0.15, "{got}");
    }

    #[test]
    fn the_encoder_finds_the_direction_the_windows_vary_along() {
        let mut rng = Rng::new(8);
        let windows: Vec<Vec<f32>> = (0..50)
            .map(|_| {
                let t = rng.below(1000) as f32 / 100.0 - 5.0;
                let e = rng.below(1000) as f32 / 1e5;
                vec![t, 2.0 * t, e, 1.0]
            })
            .collect();
        let encoder = LinearEncoder::fit(&windows, 1).unwrap();
        let norm = (1.0f64 + 4.0).sqrt();
        let axis: Vec<f64> = (0..4).map(|j| encoder.axes[(0, j)].abs()).collect();
        assert!(
            (axis[0] - 1.0 / norm).abs() < 1e-3 && (axis[1] - 2.0 / norm).abs() < 1e-3,
            "{axis:?}"
        );
        assert!(axis[2] < 1e-2 && axis[3] < 1e-9, "{axis:?}");
        // Windows drawn the same way are close; shifted ones are not.
        let shifted: Vec<Vec<f32>> = windows
            .iter()
            .map(|w| vec![w[0] + 3.0, w[1] + 6.0, w[2], 1.0])
            .collect();
        let same = encoder.fgd(&windows, &windows).unwrap();
        let apart = encoder.fgd(&windows, &shifted).unwrap();
        assert!(same < 1e-9 && (apart - 45.0).abs() < 1e-6, "{same} {apart}");
        assert!(LinearEncoder::fit(&windows[..1], 1).is_none());
    }
}
