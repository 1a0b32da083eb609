//! The sampling kernel's element-wise loops (softmax, GELU, layer normalisation, residual
//! adds) in explicit SIMD, dispatched at run time to the widest instruction set the CPU has:
//! AVX-512 (x86-64-v4), AVX2 with FMA (x86-64-v3), or a portable scalar path. Written with
//! pulp, the SIMD layer faer itself is built on, so the speed of these loops no longer depends
//! on the build profile or on what the compiler happens to vectorise.

use pulp::{Arch, Simd, WithSimd};
use std::sync::OnceLock;

/// The instruction set the CPU offers, detected once.
fn arch() -> Arch {
    static ARCH: OnceLock<Arch> = OnceLock::new();
    *ARCH.get_or_init(Arch::new)
}

/// The vector instruction set the kernel's loops run with on this CPU, for reports.
pub fn vector_isa() -> &'static str {
    struct Name;
    impl WithSimd for Name {
        type Output = usize;
        #[inline(always)]
        fn with_simd<S: Simd>(self, _simd: S) -> usize {
            S::F32_LANES
        }
    }
    match arch().dispatch(Name) {
        16 => "AVX-512 (x86-64-v4, 16 f32 lanes)",
        8 => "AVX2+FMA (x86-64-v3, 8 f32 lanes)",
        4 => "128-bit SIMD (4 f32 lanes)",
        _ => "scalar (no SIMD path for this CPU)",
    }
}

/// Clears the upper halves of the 256-bit vector registers, to call after each faer matrix
/// product: its hand-written AVX micro-kernels return with those halves in use, and the legacy
/// SSE code that runs next (the compiler's scalar code for the baseline x86-64 target: the
/// sampler's noise draws, the DDIM update, the guidance mix) then pays a transition penalty on
/// every instruction. On this project's 2-core AMD EPYC host 17,820 noise draws took 5.6 ms
/// after a denoiser call and 0.65 ms after this (`vzeroupper`, which oneDNN also issues when
/// its primitives return).
#[inline]
pub(crate) fn clear_upper_registers() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, which vzeroupper needs, and no value of this (non-AVX)
        // code lives in the upper register halves it clears.
        unsafe { std::arch::x86_64::_mm256_zeroupper() }
    }
}

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// Adding and subtracting 1.5 * 2^23 rounds to the nearest integer, which then sits in the
/// low mantissa bits of the sum.
const ROUND: f32 = 12_582_912.0;

/// e^x for x <= 0 to about 2e-7 relative error (a degree-6 polynomial after range reduction
/// by powers of two), in plain arithmetic.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    let x = x.max(-87.0);
    let n = (x * LOG2E + ROUND) - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    p * f32::from_bits((((n as i32) + 127) << 23) as u32)
}

/// [`exp_nonpositive`] on a vector of lanes.
#[inline(always)]
fn exp_nonpositive_lanes<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let x = s.max_f32s(x, s.splat_f32s(-87.0));
    let t = s.mul_add_e_f32s(x, s.splat_f32s(LOG2E), s.splat_f32s(ROUND));
    let n = s.sub_f32s(t, s.splat_f32s(ROUND));
    let r = s.negate_mul_add_e_f32s(n, s.splat_f32s(LN2_HI), x);
    let r = s.negate_mul_add_e_f32s(n, s.splat_f32s(LN2_LO), r);
    let mut p = s.splat_f32s(1.0 / 720.0);
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = s.mul_add_e_f32s(p, r, s.splat_f32s(c));
    }
    // 2^n: the integer n is the low bits of t; move it, biased, into the exponent field.
    let bias = 127u32.wrapping_sub(ROUND.to_bits());
    let exponent = s.wrapping_dyn_shl_u32s(
        s.add_u32s(s.transmute_u32s_f32s(t), s.splat_u32s(bias)),
        s.splat_u32s(23),
    );
    s.mul_f32s(p, s.transmute_f32s_u32s(exponent))
}

/// The error function to about 1.5e-7 (Abramowitz and Stegun 7.1.26).
#[inline(always)]
pub(crate) fn erf(x: f32) -> f32 {
    let a = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * a);
    let poly = t
        * (0.254_829_6
            + t * (-0.284_496_74 + t * (1.421_413_8 + t * (-1.453_152_1 + t * 1.061_405_4))));
    let y = 1.0 - poly * exp_nonpositive(-a * a);
    y.copysign(x)
}

/// GELU (the exact, erf-based form that burn's `gelu` computes).
#[inline(always)]
pub(crate) fn gelu(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2))
}

/// [`gelu`] on a vector of lanes.
#[inline(always)]
fn gelu_lanes<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let (erf, _) = erf_and_gaussian_lanes(s, x);
    s.mul_f32s(
        s.mul_f32s(s.splat_f32s(0.5), x),
        s.add_f32s(s.splat_f32s(1.0), erf),
    )
}

/// erf(x / sqrt 2) and e^(-x^2 / 2) on a vector of lanes (Abramowitz and Stegun 7.1.26, whose
/// exponential is the Gaussian itself): what GELU and its derivative are made of.
#[inline(always)]
fn erf_and_gaussian_lanes<S: Simd>(s: S, x: S::f32s) -> (S::f32s, S::f32s) {
    let z = s.mul_f32s(x, s.splat_f32s(std::f32::consts::FRAC_1_SQRT_2));
    let a = s.abs_f32s(z);
    let one = s.splat_f32s(1.0);
    let t = s.div_f32s(one, s.mul_add_e_f32s(a, s.splat_f32s(0.327_591_1), one));
    let mut poly = s.splat_f32s(1.061_405_4);
    for c in [-1.453_152_1, 1.421_413_8, -0.284_496_74, 0.254_829_6] {
        poly = s.mul_add_e_f32s(poly, t, s.splat_f32s(c));
    }
    poly = s.mul_f32s(poly, t);
    let e = exp_nonpositive_lanes(s, s.neg_f32s(s.mul_f32s(a, a)));
    let magnitude = s.negate_mul_add_e_f32s(poly, e, one);
    // erf takes the sign of its argument.
    let sign = s.and_u32s(s.transmute_u32s_f32s(z), s.splat_u32s(0x8000_0000));
    let erf = s.transmute_f32s_u32s(s.or_u32s(s.transmute_u32s_f32s(magnitude), sign));
    (erf, e)
}

/// The exponentials of a row's softmax in place, each `e^(v - max)`, without dividing by their
/// sum: returns the inverse of the sum, so that a caller can scale what it computes from the
/// weights (fewer values than the row) instead of the row. The tail shorter than a vector goes
/// through the vector path too, as one partial vector.
pub(crate) fn softmax_unnormalised(row: &mut [f32]) -> f32 {
    struct Softmax<'a>(&'a mut [f32]);
    impl WithSimd for Softmax<'_> {
        type Output = f32;
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) -> f32 {
            let (head, tail) = S::as_mut_simd_f32s(self.0);
            let mut max = tail.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            if !head.is_empty() {
                let lanes = head
                    .iter()
                    .fold(s.splat_f32s(f32::NEG_INFINITY), |m, &v| s.max_f32s(m, v));
                max = max.max(s.reduce_max_f32s(lanes));
            }
            let shift = s.splat_f32s(max);
            let mut sum = s.splat_f32s(0.0);
            for v in head.iter_mut() {
                *v = exp_nonpositive_lanes(s, s.sub_f32s(*v, shift));
                sum = s.add_f32s(sum, *v);
            }
            let mut total = s.reduce_sum_f32s(sum);
            if !tail.is_empty() {
                // The lanes past the tail hold 0 - max; their values are never stored.
                let e = exp_nonpositive_lanes(s, s.sub_f32s(s.partial_load_f32s(tail), shift));
                s.partial_store_f32s(tail, e);
                total += tail.iter().sum::<f32>();
            }
            1.0 / total
        }
    }
    arch().dispatch(Softmax(row))
}

/// Softmax of one row in place.
#[cfg(test)]
pub(crate) fn softmax_row(row: &mut [f32]) {
    let inverse = softmax_unnormalised(row);
    for v in row.iter_mut() {
        *v *= inverse;
    }
}

/// GELU of every value in place.
pub(crate) fn gelu_in_place(values: &mut [f32]) {
    struct Gelu<'a>(&'a mut [f32]);
    impl WithSimd for Gelu<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let (head, tail) = S::as_mut_simd_f32s(self.0);
            for v in head.iter_mut() {
                *v = gelu_lanes(s, *v);
            }
            for v in tail.iter_mut() {
                *v = gelu(*v);
            }
        }
    }
    arch().dispatch(Gelu(values));
}

/// Multiplies each gradient by the GELU's derivative at its input, `Phi(x) + x phi(x)`: the
/// backward step of [`gelu_in_place`] (`gradient` and `input` of one length).
pub(crate) fn gelu_backward_in_place(gradient: &mut [f32], input: &[f32]) {
    struct GeluBackward<'a>(&'a mut [f32], &'a [f32]);
    impl WithSimd for GeluBackward<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let (head, tail) = S::as_mut_simd_f32s(self.0);
            let (input_head, input_tail) = S::as_simd_f32s(self.1);
            for (g, &x) in head.iter_mut().zip(input_head) {
                *g = s.mul_f32s(*g, gelu_derivative_lanes(s, x));
            }
            for (g, &x) in tail.iter_mut().zip(input_tail) {
                *g *= gelu_derivative(x);
            }
        }
    }
    arch().dispatch(GeluBackward(gradient, input));
}

/// d GELU / dx, `Phi(x) + x phi(x)`.
#[inline(always)]
pub(crate) fn gelu_derivative(x: f32) -> f32 {
    let cdf = 0.5 * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
    cdf + x * exp_nonpositive(-0.5 * x * x) * INVERSE_SQRT_TAU
}

/// 1 / sqrt(2 pi).
const INVERSE_SQRT_TAU: f32 = 0.398_942_3;

/// [`gelu_derivative`] on a vector of lanes.
#[inline(always)]
fn gelu_derivative_lanes<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let (erf, e) = erf_and_gaussian_lanes(s, x);
    let cdf = s.mul_f32s(s.splat_f32s(0.5), s.add_f32s(s.splat_f32s(1.0), erf));
    s.mul_add_e_f32s(s.mul_f32s(x, e), s.splat_f32s(INVERSE_SQRT_TAU), cdf)
}

/// `into[i] += delta[i]` over the shorter of the two.
pub(crate) fn add_into(into: &mut [f32], delta: &[f32]) {
    struct Add<'a>(&'a mut [f32], &'a [f32]);
    impl WithSimd for Add<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let n = self.0.len().min(self.1.len());
            let (head, tail) = S::as_mut_simd_f32s(&mut self.0[..n]);
            let (delta_head, delta_tail) = S::as_simd_f32s(&self.1[..n]);
            for (a, b) in head.iter_mut().zip(delta_head) {
                *a = s.add_f32s(*a, *b);
            }
            for (a, b) in tail.iter_mut().zip(delta_tail) {
                *a += b;
            }
        }
    }
    arch().dispatch(Add(into, delta));
}

/// Layer normalisation of every `gamma.len()`-wide row of `x` into `out`.
pub(crate) fn layer_norm(x: &[f32], gamma: &[f32], beta: &[f32], epsilon: f32, out: &mut [f32]) {
    struct Norm<'a> {
        x: &'a [f32],
        gamma: &'a [f32],
        beta: &'a [f32],
        epsilon: f32,
        out: &'a mut [f32],
    }
    impl WithSimd for Norm<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let d = self.gamma.len();
            let (gamma_head, gamma_tail) = S::as_simd_f32s(self.gamma);
            let (beta_head, beta_tail) = S::as_simd_f32s(self.beta);
            for (row, o) in self.x.chunks_exact(d).zip(self.out.chunks_exact_mut(d)) {
                let (head, tail) = S::as_simd_f32s(row);
                let sum = head
                    .iter()
                    .fold(s.splat_f32s(0.0), |acc, &v| s.add_f32s(acc, v));
                let mean = (s.reduce_sum_f32s(sum) + tail.iter().sum::<f32>()) / d as f32;
                let centre = s.splat_f32s(mean);
                let squares = head.iter().fold(s.splat_f32s(0.0), |acc, &v| {
                    let c = s.sub_f32s(v, centre);
                    s.mul_add_e_f32s(c, c, acc)
                });
                let tail_squares: f32 = tail.iter().map(|v| (v - mean) * (v - mean)).sum();
                let var = (s.reduce_sum_f32s(squares) + tail_squares) / d as f32;
                let inv = 1.0 / (var + self.epsilon).sqrt();
                let scale = s.splat_f32s(inv);
                let (out_head, out_tail) = S::as_mut_simd_f32s(o);
                for (((o, &v), &g), &b) in
                    out_head.iter_mut().zip(head).zip(gamma_head).zip(beta_head)
                {
                    let normalised = s.mul_f32s(s.sub_f32s(v, centre), scale);
                    *o = s.mul_add_e_f32s(normalised, g, b);
                }
                for (((o, &v), &g), &b) in
                    out_tail.iter_mut().zip(tail).zip(gamma_tail).zip(beta_tail)
                {
                    *o = (v - mean) * inv * g + b;
                }
            }
        }
    }
    arch().dispatch(Norm {
        x,
        gamma,
        beta,
        epsilon,
        out,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values over a range wide enough to cover every lane, the tail and both signs.
    fn ramp(len: usize, from: f32, to: f32) -> Vec<f32> {
        (0..len)
            .map(|i| from + (to - from) * i as f32 / (len - 1).max(1) as f32)
            .collect()
    }

    #[test]
    fn the_vector_loops_compute_what_the_scalar_formulas_give() {
        // 37 is no multiple of any lane count, so every path has a tail.
        let x = ramp(37, -6.0, 5.0);
        let mut g = x.clone();
        gelu_in_place(&mut g);
        for (v, got) in x.iter().zip(&g) {
            let exact = 0.5 * v * (1.0 + libm::erf((v / std::f32::consts::SQRT_2) as f64) as f32);
            assert!(
                (got - exact).abs() < 2e-6,
                "gelu({v}) = {got}, expected {exact}"
            );
        }
        let mut row = ramp(37, -9.0, 3.0);
        let reference: Vec<f64> = {
            let max = 3.0f64;
            let e: Vec<f64> = row.iter().map(|&v| (v as f64 - max).exp()).collect();
            let total: f64 = e.iter().sum();
            e.iter().map(|v| v / total).collect()
        };
        softmax_row(&mut row);
        for (got, want) in row.iter().zip(&reference) {
            assert!((*got as f64 - want).abs() < 1e-6, "{got} vs {want}");
        }
        let mut slope = vec![1.0f32; x.len()];
        gelu_backward_in_place(&mut slope, &x);
        for (v, got) in x.iter().zip(&slope) {
            let v64 = *v as f64;
            let exact = 0.5 * (1.0 + libm::erf(v64 / std::f64::consts::SQRT_2))
                + v64 * (-0.5 * v64 * v64).exp() / (2.0 * std::f64::consts::PI).sqrt();
            assert!(
                (*got as f64 - exact).abs() < 2e-6,
                "gelu'({v}) = {got}, expected {exact}"
            );
        }
        let mut sum = ramp(37, 0.0, 1.0);
        add_into(&mut sum, &ramp(37, 1.0, 0.0));
        assert!(sum.iter().all(|v| (v - 1.0).abs() < 1e-6), "{sum:?}");
    }

    #[test]
    fn layer_norm_gives_zero_mean_unit_variance_before_the_affine() {
        let d = 21;
        let x: Vec<f32> = ramp(2 * d, -3.0, 8.0).iter().map(|v| v * v).collect();
        let gamma = vec![2.0f32; d];
        let beta = vec![0.5f32; d];
        let mut out = vec![0.0f32; 2 * d];
        layer_norm(&x, &gamma, &beta, 1e-5, &mut out);
        for row in out.chunks_exact(d) {
            let unscaled: Vec<f64> = row.iter().map(|v| ((v - 0.5) / 2.0) as f64).collect();
            let mean = unscaled.iter().sum::<f64>() / d as f64;
            let var = unscaled.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d as f64;
            assert!(mean.abs() < 1e-5, "mean {mean}");
            assert!((var - 1.0).abs() < 1e-3, "variance {var}");
        }
        assert!(!vector_isa().is_empty());
    }

    #[test]
    fn the_exponential_is_accurate_where_softmax_uses_it() {
        let mut worst = 0.0f32;
        for i in 0..20_000 {
            let x = -(i as f32) * 0.004;
            let rel = (exp_nonpositive(x) - x.exp()).abs() / x.exp().max(1e-30);
            worst = worst.max(rel);
        }
        assert!(worst < 1e-6, "relative error {worst}");
        assert!(exp_nonpositive(-1e9) < 1e-37);
        for i in -4000..4000 {
            let x = i as f32 * 0.001;
            let exact = libm::erf(x as f64) as f32;
            assert!(
                (erf(x) - exact).abs() < 5e-7,
                "erf({x}): {} vs {exact}",
                erf(x)
            );
        }
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }
}
