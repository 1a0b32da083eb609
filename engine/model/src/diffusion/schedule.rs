//! The noise schedule and the sampler update: the cosine schedule (Nichol and Dhariwal 2021)
//! over T training steps, and the deterministic DDIM update (Song et al. 2021, eta = 0) over a
//! chosen subset of steps, the paper's "reduced number of diffusion steps" for real time. The
//! network may predict the noise (epsilon, as in the paper), the clean motion x0, v, or the
//! clean motion through an identity skip (x0_skip).

use engine_core::rng::Rng;

/// What the denoiser predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Prediction {
    /// The added noise.
    Epsilon,
    /// The clean sample.
    X0,
    /// v = sqrt(a) eps - sqrt(1 - a) x0.
    V,
    /// The clean sample through a skip from the input: x0 = sqrt(a) x_t + sqrt(1 - a) F,
    /// EDM's preconditioning (Karras et al. 2022) for unit-variance data, so that at low
    /// noise the network only corrects its input instead of rebuilding every detail of the
    /// motion through its latent; trained on the x0 error, so that the loss weights the noise
    /// levels as `X0` does (F's target is -v, but a v loss would weight the clean end by
    /// 1 / (1 - a)).
    #[serde(rename = "x0_skip")]
    X0Skip,
}

impl Prediction {
    /// Parses `epsilon`, `x0`, `v` or `x0_skip`.
    pub fn parse(text: &str) -> Option<Prediction> {
        match text {
            "epsilon" | "eps" => Some(Prediction::Epsilon),
            "x0" => Some(Prediction::X0),
            "v" => Some(Prediction::V),
            "x0_skip" | "x0-skip" => Some(Prediction::X0Skip),
            _ => None,
        }
    }

    /// The factor that turns an error in this target into the error of the clean-motion
    /// estimate at signal level `a`, for the kinds trained on that error (`X0Skip`); none for
    /// the others, trained on their own target's error.
    pub fn x0_error_scale(self, a: f64) -> Option<f32> {
        match self {
            Prediction::X0Skip => Some((1.0 - a).sqrt() as f32),
            Prediction::Epsilon | Prediction::X0 | Prediction::V => None,
        }
    }
}

/// How training draws the noise level of each window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepDraw {
    /// Every step of the schedule equally often (DDPM's draw, the paper's).
    #[default]
    Uniform,
    /// ln sigma normal with mean -1.2 and deviation 1.2, sigma = sqrt((1 - a) / a) (EDM's
    /// training distribution, Karras et al. 2022): most draws near the clean end, where an x0
    /// denoiser has to give back the fine dynamics of a nearly clean motion and a uniform draw
    /// rarely lands.
    Edm,
}

impl StepDraw {
    /// EDM's mean of ln sigma.
    const EDM_MEAN: f64 = -1.2;
    /// EDM's deviation of ln sigma.
    const EDM_STD: f64 = 1.2;

    /// One training step (1..=T) of `schedule`.
    pub fn draw(self, schedule: &NoiseSchedule, rng: &mut Rng) -> usize {
        match self {
            StepDraw::Uniform => 1 + rng.below(schedule.steps()),
            StepDraw::Edm => {
                let sigma = (StepDraw::EDM_MEAN + StepDraw::EDM_STD * rng.normal()).exp();
                schedule.step_of_level(1.0 / (1.0 + sigma * sigma))
            }
        }
    }
}

/// A diffusion noise schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    /// Cumulative signal level alpha-bar of each training step (1-based step t at index t - 1).
    pub alpha_bar: Vec<f64>,
}

impl NoiseSchedule {
    /// The cosine schedule with `steps` training steps (offset s = 0.008, betas capped at
    /// 0.999).
    pub fn cosine(steps: usize) -> NoiseSchedule {
        let steps = steps.max(1);
        let f = |t: f64| {
            let s = 0.008;
            ((t / steps as f64 + s) / (1.0 + s) * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let mut alpha_bar = Vec::with_capacity(steps);
        let mut acc = 1.0;
        for t in 1..=steps {
            let beta = (1.0 - f(t as f64) / f((t - 1) as f64)).clamp(0.0, 0.999);
            acc *= 1.0 - beta;
            alpha_bar.push(acc);
        }
        NoiseSchedule { alpha_bar }
    }

    /// Training steps.
    pub fn steps(&self) -> usize {
        self.alpha_bar.len()
    }

    /// Alpha-bar of step `t` (1-based); 1 for t = 0 (no noise).
    pub fn level(&self, t: usize) -> f64 {
        if t == 0 {
            1.0
        } else {
            self.alpha_bar[(t - 1).min(self.alpha_bar.len() - 1)]
        }
    }

    /// The step (1..=T) whose signal level is nearest `a` on a log-SNR scale.
    pub fn step_of_level(&self, a: f64) -> usize {
        let log_snr = |a: f64| (a / (1.0 - a).max(1e-12)).max(1e-12).ln();
        let target = log_snr(a.clamp(1e-12, 1.0 - 1e-12));
        // alpha-bar falls with the step: the first index at or below `a`, or the one before.
        let after = self.alpha_bar.partition_point(|&level| level > a);
        let candidates = [after.saturating_sub(1), after.min(self.alpha_bar.len() - 1)];
        let best = candidates
            .into_iter()
            .min_by(|&i, &j| {
                let di = (log_snr(self.alpha_bar[i]) - target).abs();
                let dj = (log_snr(self.alpha_bar[j]) - target).abs();
                di.total_cmp(&dj)
            })
            .unwrap_or(0);
        best + 1
    }

    /// x_t = sqrt(a) x0 + sqrt(1 - a) eps.
    pub fn add_noise(&self, x0: &[f32], noise: &[f32], t: usize) -> Vec<f32> {
        let a = self.level(t);
        let (sa, sn) = (a.sqrt() as f32, (1.0 - a).sqrt() as f32);
        x0.iter().zip(noise).map(|(x, e)| sa * x + sn * e).collect()
    }

    /// The training target of a prediction type for (x0, noise) at step t.
    pub fn target(&self, kind: Prediction, x0: &[f32], noise: &[f32], t: usize) -> Vec<f32> {
        let a = self.level(t);
        let (sa, sn) = (a.sqrt() as f32, (1.0 - a).sqrt() as f32);
        match kind {
            Prediction::Epsilon => noise.to_vec(),
            Prediction::X0 => x0.to_vec(),
            Prediction::V => x0.iter().zip(noise).map(|(x, e)| sa * e - sn * x).collect(),
            Prediction::X0Skip => x0.iter().zip(noise).map(|(x, e)| sn * x - sa * e).collect(),
        }
    }

    /// `count` sampling steps from T down, largest first: step i is T (1 - i / count)^spacing
    /// rounded up, at least 1. Spacing 1 spreads them evenly (the DDIM paper's choice); above
    /// 1 they crowd towards the clean end, as Karras et al.'s (2022) rho schedule does, so
    /// that the last clean-motion estimate is made from a nearly clean input instead of one at
    /// step T / count. Steps that round to the same value are kept once.
    pub fn ddim_steps(&self, count: usize, spacing: f64) -> Vec<usize> {
        self.ddim_steps_from(self.steps(), count, spacing)
    }

    /// [`NoiseSchedule::ddim_steps`] over the part of the schedule from step `start` (clamped
    /// to 1..=T) down: the steps of a run that starts from a motion noised to `start` instead
    /// of from pure noise (SDEdit, Meng et al. 2022).
    pub fn ddim_steps_from(&self, start: usize, count: usize, spacing: f64) -> Vec<usize> {
        let t = start.clamp(1, self.steps());
        let count = count.clamp(1, t);
        let spacing = if spacing.is_finite() && spacing > 0.0 {
            spacing
        } else {
            1.0
        };
        let mut steps: Vec<usize> = (0..count)
            .map(|i| {
                let fraction = ((count - i) as f64 / count as f64).powf(spacing);
                // Rounded up (less a hair for the powers' rounding error), so that spacing 1
                // gives exactly the integer steps T - floor(i T / count) of the even schedule.
                ((t as f64 * fraction - 1e-6).ceil() as usize).clamp(1, t)
            })
            .collect();
        steps.dedup();
        steps
    }

    /// (x0, eps) estimates from a network output at step t.
    pub fn estimates(
        &self,
        kind: Prediction,
        xt: &[f32],
        output: &[f32],
        t: usize,
    ) -> (Vec<f32>, Vec<f32>) {
        let a = self.level(t);
        let (sa, sn) = (a.sqrt() as f32, (1.0 - a).sqrt() as f32);
        match kind {
            Prediction::Epsilon => (
                xt.iter()
                    .zip(output)
                    .map(|(x, e)| (x - sn * e) / sa)
                    .collect(),
                output.to_vec(),
            ),
            Prediction::X0 => (
                output.to_vec(),
                xt.iter()
                    .zip(output)
                    .map(|(x, x0)| (x - sa * x0) / sn.max(1e-6))
                    .collect(),
            ),
            Prediction::V => (
                xt.iter()
                    .zip(output)
                    .map(|(x, v)| sa * x - sn * v)
                    .collect(),
                xt.iter()
                    .zip(output)
                    .map(|(x, v)| sn * x + sa * v)
                    .collect(),
            ),
            Prediction::X0Skip => (
                xt.iter()
                    .zip(output)
                    .map(|(x, f)| sa * x + sn * f)
                    .collect(),
                xt.iter()
                    .zip(output)
                    .map(|(x, f)| sn * x - sa * f)
                    .collect(),
            ),
        }
    }

    /// One deterministic DDIM step from step `t` to step `next` (< t; 0 gives the clean
    /// estimate).
    pub fn ddim_step(
        &self,
        kind: Prediction,
        xt: &[f32],
        output: &[f32],
        t: usize,
        next: usize,
    ) -> Vec<f32> {
        self.ddim_update(kind, xt, output, (t, next), 0.0)
    }

    /// One DDIM step from `steps.0` to `steps.1` with stochasticity `eta` (Song et al. 2021,
    /// eq. 16): fresh unit Gaussian noise is drawn from `rng`, one value per element, only when
    /// the step adds some (eta above 0 and a next step above 0).
    pub fn ddim_step_eta(
        &self,
        kind: Prediction,
        xt: &[f32],
        output: &[f32],
        (t, next): (usize, usize),
        eta: f32,
        rng: &mut Rng,
    ) -> Vec<f32> {
        if eta <= 0.0 || next == 0 {
            return self.ddim_update(kind, xt, output, (t, next), 0.0);
        }
        let (a, a_next) = (self.level(t), self.level(next));
        let sigma =
            eta as f64 * ((1.0 - a_next) / (1.0 - a)).sqrt() * (1.0 - a / a_next).max(0.0).sqrt();
        let mut x = self.ddim_update(kind, xt, output, (t, next), sigma);
        for v in &mut x {
            *v += sigma as f32 * rng.normal() as f32;
        }
        x
    }

    /// The DDIM update to `steps.1` before any fresh noise: the clean estimate at the next
    /// level's signal and the noise estimate at what is left of its noise after `sigma`.
    fn ddim_update(
        &self,
        kind: Prediction,
        xt: &[f32],
        output: &[f32],
        (t, next): (usize, usize),
        sigma: f64,
    ) -> Vec<f32> {
        let (x0, eps) = self.estimates(kind, xt, output, t);
        let a = self.level(next);
        let (sa, sn) = (
            a.sqrt() as f32,
            (1.0 - a - sigma * sigma).max(0.0).sqrt() as f32,
        );
        x0.iter().zip(&eps).map(|(x, e)| sa * x + sn * e).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cosine_schedule_falls_from_one_to_almost_zero() {
        let s = NoiseSchedule::cosine(1000);
        assert_eq!(s.steps(), 1000);
        assert!(s.level(1) > 0.999 && s.level(1) < 1.0);
        assert!(s.level(1000) < 1e-4);
        assert!(s.alpha_bar.windows(2).all(|w| w[1] < w[0]));
        // Half-way the signal level is near cos^2(pi/4) = 0.5.
        assert!((s.level(500) - 0.5).abs() < 0.02, "{}", s.level(500));
    }

    #[test]
    fn ddim_with_the_true_noise_recovers_the_sample_for_every_prediction_type() {
        let s = NoiseSchedule::cosine(100);
        let x0: Vec<f32> = (0..16).map(|i| (i as f32 * 0.3).sin()).collect();
        let noise: Vec<f32> = (0..16).map(|i| (i as f32 * 1.7).cos()).collect();
        for kind in [
            Prediction::Epsilon,
            Prediction::X0,
            Prediction::V,
            Prediction::X0Skip,
        ] {
            for spacing in [1.0, 3.0] {
                let steps = s.ddim_steps(10, spacing);
                // At spacing 3 the two cleanest steps (0.1 and 0.8) both round up to step 1.
                assert_eq!(steps.len(), if spacing == 1.0 { 10 } else { 9 });
                assert_eq!(steps[0], 100);
                let mut x = s.add_noise(&x0, &noise, steps[0]);
                for (i, &t) in steps.iter().enumerate() {
                    let next = steps.get(i + 1).copied().unwrap_or(0);
                    // An oracle network: the exact target for the current x_t.
                    let output = s.target(kind, &x0, &noise, t);
                    x = s.ddim_step(kind, &x, &output, t, next);
                }
                let worst = x
                    .iter()
                    .zip(&x0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f32::max);
                assert!(worst < 1e-3, "{kind:?} at spacing {spacing}: {worst}");
            }
        }
        assert_eq!(s.ddim_steps(500, 1.0).len(), 100);
    }

    #[test]
    fn steps_crowd_towards_the_clean_end_as_the_spacing_grows() {
        let s = NoiseSchedule::cosine(1000);
        let even = s.ddim_steps(10, 1.0);
        assert_eq!(
            even,
            vec![1000, 900, 800, 700, 600, 500, 400, 300, 200, 100]
        );
        assert_eq!(
            s.ddim_steps(3, 1.0),
            vec![1000, 667, 334],
            "T - floor(i T / count)"
        );
        let cubic = s.ddim_steps(10, 3.0);
        assert_eq!(cubic.len(), 10);
        assert_eq!(cubic[0], 1000);
        assert_eq!(
            &cubic[6..],
            &[64, 27, 8, 1],
            "the cubes of 0.4 to 0.1, times 1000"
        );
        assert!(cubic.windows(2).all(|w| w[1] < w[0]), "{cubic:?}");
        // Every cubic step after the first lies nearer the clean end than its even twin.
        assert!(cubic.iter().zip(&even).skip(1).all(|(c, e)| c < e));
        // A spacing that is no number falls back to even steps.
        assert_eq!(s.ddim_steps(10, f64::NAN), even);
        // Of 50 cubic steps, the five cleanest (1000 (k/50)^3 for k = 1 to 5, at most 1) all
        // round up to step 1, kept once.
        let crowded = s.ddim_steps(50, 3.0);
        assert_eq!(crowded.len(), 46, "{crowded:?}");
        assert_eq!(&crowded[43..], &[3, 2, 1], "{crowded:?}");
        assert!(crowded.windows(2).all(|w| w[1] < w[0]), "{crowded:?}");
    }

    #[test]
    fn the_scaled_error_of_a_skip_output_is_the_error_of_its_clean_estimate() {
        let s = NoiseSchedule::cosine(1000);
        let x0: Vec<f32> = (0..12).map(|i| (i as f32 * 0.7).sin()).collect();
        let noise: Vec<f32> = (0..12).map(|i| (i as f32 * 1.3).cos()).collect();
        let output: Vec<f32> = (0..12).map(|i| 0.1 * i as f32 - 0.5).collect();
        for t in [1, 20, 500, 1000] {
            let xt = s.add_noise(&x0, &noise, t);
            let target = s.target(Prediction::X0Skip, &x0, &noise, t);
            let (estimate, _) = s.estimates(Prediction::X0Skip, &xt, &output, t);
            let scale = Prediction::X0Skip.x0_error_scale(s.level(t)).unwrap();
            for k in 0..12 {
                let scaled = scale * (output[k] - target[k]);
                let clean = estimate[k] - x0[k];
                assert!(
                    (scaled - clean).abs() < 1e-4,
                    "t {t}, {k}: {scaled} against {clean}"
                );
            }
        }
        // At the clean end the estimate is nearly the input whatever the network says.
        let xt = s.add_noise(&x0, &noise, 1);
        let (estimate, _) = s.estimates(Prediction::X0Skip, &xt, &output, 1);
        let worst = estimate
            .iter()
            .zip(&xt)
            .map(|(e, x)| (e - x).abs())
            .fold(0.0, f32::max);
        assert!(worst < 0.02, "{worst}");
        assert_eq!(Prediction::X0.x0_error_scale(0.3), None);
        assert_eq!(Prediction::parse("x0_skip"), Some(Prediction::X0Skip));
    }

    #[test]
    fn a_run_from_part_way_spreads_its_steps_below_the_start() {
        let s = NoiseSchedule::cosine(1000);
        assert_eq!(
            s.ddim_steps_from(400, 4, 1.0),
            vec![400, 300, 200, 100],
            "400 - floor(i 400 / 4)"
        );
        assert_eq!(s.ddim_steps_from(1000, 10, 3.0), s.ddim_steps(10, 3.0));
        // A start beyond the schedule is the whole schedule; below step 1 it is step 1 alone.
        assert_eq!(s.ddim_steps_from(5000, 10, 1.0), s.ddim_steps(10, 1.0));
        assert_eq!(s.ddim_steps_from(0, 10, 1.0), vec![1]);
        // More steps than the part holds give each of its steps once.
        assert_eq!(s.ddim_steps_from(3, 10, 1.0), vec![3, 2, 1]);
    }

    #[test]
    fn the_edm_draw_puts_most_noise_levels_near_the_clean_end() {
        let s = NoiseSchedule::cosine(1000);
        // The step of a level is the one whose level is nearest it.
        for t in [1, 37, 500, 999, 1000] {
            assert_eq!(s.step_of_level(s.level(t)), t);
        }
        assert_eq!(s.step_of_level(1.0), 1);
        assert_eq!(s.step_of_level(0.0), 1000);
        let draws = 20_000;
        let share = |draw: StepDraw, below: f64| {
            let mut rng = Rng::new(7);
            let hits = (0..draws)
                .filter(|_| {
                    let t = draw.draw(&s, &mut rng);
                    assert!((1..=1000).contains(&t));
                    s.level(t) < below
                })
                .count();
            hits as f64 / draws as f64
        };
        // sigma above 1 (a below 1/2) is ln sigma one deviation above EDM's mean: 15.9%.
        let edm_noisy = share(StepDraw::Edm, 0.5);
        assert!((edm_noisy - 0.159).abs() < 0.015, "{edm_noisy}");
        // Half the draws lie below sigma = exp(-1.2), a = 1 / (1 + exp(-2.4)) = 0.917.
        let edm_below_median = share(StepDraw::Edm, 1.0 / (1.0 + (-2.4f64).exp()));
        assert!((edm_below_median - 0.5).abs() < 0.02, "{edm_below_median}");
        let uniform_noisy = share(StepDraw::Uniform, 0.5);
        assert!((uniform_noisy - 0.5).abs() < 0.02, "{uniform_noisy}");
    }

    #[test]
    fn a_stochastic_step_swaps_part_of_the_noise_for_fresh_noise() {
        let s = NoiseSchedule::cosine(1000);
        let len = 40_000;
        let mut rng = Rng::new(3);
        let unit = |rng: &mut Rng| (0..len).map(|_| rng.normal() as f32).collect::<Vec<f32>>();
        let (x0, noise) = (unit(&mut rng), unit(&mut rng));
        // The step draws its fresh noise from the generator it is given, in order.
        let fresh = unit(&mut rng.clone());
        let (t, next) = (600, 400);
        let xt = s.add_noise(&x0, &noise, t);
        // An oracle x0 network, so that the noise estimate is the true noise.
        let deterministic = s.ddim_step(Prediction::X0, &xt, &x0, t, next);
        assert_eq!(
            s.ddim_step_eta(Prediction::X0, &xt, &x0, (t, next), 0.0, &mut rng.clone()),
            deterministic
        );
        let (a, a_next) = (s.level(t), s.level(next));
        let sigma = ((1.0 - a_next) / (1.0 - a)).sqrt() * (1.0 - a / a_next).sqrt();
        let stochastic =
            s.ddim_step_eta(Prediction::X0, &xt, &x0, (t, next), 1.0, &mut rng.clone());
        let mean = |f: &dyn Fn(usize) -> f64| (0..len).map(f).sum::<f64>() / len as f64;
        let residual = |x: &[f32], i: usize| (x[i] - a_next.sqrt() as f32 * x0[i]) as f64;
        // Both keep the clean part and a noise part of the next level's size.
        for x in [&deterministic, &stochastic] {
            let variance = mean(&|i| residual(x, i).powi(2));
            assert!((variance - (1.0 - a_next)).abs() < 0.02, "{variance}");
        }
        // Only the stochastic one carries the fresh noise, sigma of it.
        let carried = mean(&|i| residual(&stochastic, i) * fresh[i] as f64);
        assert!(
            sigma > 0.2 && (carried - sigma).abs() < 0.02,
            "{carried} {sigma}"
        );
        assert!(mean(&|i| residual(&deterministic, i) * fresh[i] as f64).abs() < 0.02);
        // The last step (to step 0) adds nothing.
        assert_eq!(
            s.ddim_step_eta(Prediction::X0, &xt, &x0, (t, 0), 1.0, &mut rng.clone()),
            s.ddim_step(Prediction::X0, &xt, &x0, t, 0)
        );
    }
}
