//! Hero-wavelength spectral sampling (Wilkie et al. 2014, "Hero wavelength spectral
//! sampling", CGF 33(4)) with pbrt-v4's visible-wavelength pdf (physics notes §4.4, §7.3).
//!
//! A path carries [`HERO_COUNT`] = 4 wavelengths: a hero drawn with one random number u and
//! three more at u + j/4 (mod 1) through the same inverse CDF, so they are stratified over the
//! pdf and equally distributed. Each wavelength λ_j has its own pdf p_j; the Monte Carlo
//! estimate of a sensor value ∫ L r dλ is
//!
//! ```text
//!     ⟨I⟩ = (1/4) Σ_j L(λ_j) r(λ_j) / p(λ_j)
//! ```
//!
//! [`HeroSample::estimate`] evaluates that for K response curves (x̄ȳz̄, or a camera's
//! r_R r_G r_B); the renderer multiplies [`HeroSample::eval`] values of every spectrum it
//! meets along the path and calls it once per path. Averaging over paths converges to the
//! exact integral: the method is unbiased.

use serde::{Deserialize, Serialize};

use super::{Nm, SpectralValue, Spectrum};

/// Wavelengths carried per path.
pub const HERO_COUNT: usize = 4;

/// How wavelengths are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WavelengthSampler {
    /// pbrt-v4's visible pdf p(λ) ∝ 1/cosh²(0.0072 (λ − 538)) on [360, 830] nm, which roughly
    /// follows x̄ + ȳ + z̄ and keeps every wavelength reachable.
    Visible,
    /// Uniform on [lo, hi] nm.
    Uniform {
        /// Lower end (nm).
        lo: Nm,
        /// Upper end (nm).
        hi: Nm,
    },
}

/// Shape constants of the visible pdf (pbrt-v4 `SampleVisibleWavelengths`).
const VIS_CENTRE: Nm = 538.0;
const VIS_B: f64 = 0.0072;
const VIS_LO: Nm = 360.0;
const VIS_HI: Nm = 830.0;

/// tanh(B (λ − 538)) at the support's ends: the CDF is (tanh(B(λ−538)) − T_LO)/(T_HI − T_LO).
fn vis_tanh_ends() -> (f64, f64) {
    ((VIS_B * (VIS_LO - VIS_CENTRE)).tanh(), (VIS_B * (VIS_HI - VIS_CENTRE)).tanh())
}

impl WavelengthSampler {
    /// λ = P⁻¹(u) for u in [0, 1). For `Visible`, λ = 538 + atanh(T_lo + u (T_hi − T_lo))/B,
    /// the exact inverse of the normalised CDF (pbrt's rounded constants 0.85691062 and
    /// 1.82750197 are T_lo and T_hi − T_lo to 1e-7; its result can overshoot 830 nm slightly,
    /// this one cannot).
    pub fn sample(self, u: f64) -> Nm {
        let u = u.clamp(0.0, 1.0);
        match self {
            WavelengthSampler::Visible => {
                let (t0, t1) = vis_tanh_ends();
                (VIS_CENTRE + (t0 + u * (t1 - t0)).atanh() / VIS_B).clamp(VIS_LO, VIS_HI)
            }
            WavelengthSampler::Uniform { lo, hi } => lo + u * (hi - lo),
        }
    }

    /// The pdf (1/nm) at `lambda`; zero outside the support. For `Visible`,
    /// p(λ) = B / ((T_hi − T_lo) cosh²(B (λ − 538))), which integrates to 1 exactly
    /// (pbrt's constant 0.0039398042 is this B/(T_hi − T_lo) rounded, 6e-5 below 1).
    pub fn pdf(self, lambda: Nm) -> f64 {
        match self {
            WavelengthSampler::Visible if (VIS_LO..=VIS_HI).contains(&lambda) => {
                let (t0, t1) = vis_tanh_ends();
                VIS_B / ((t1 - t0) * (VIS_B * (lambda - VIS_CENTRE)).cosh().powi(2))
            }
            WavelengthSampler::Uniform { lo, hi } if (lo..=hi).contains(&lambda) => 1.0 / (hi - lo),
            _ => 0.0,
        }
    }

    /// The CDF P(λ) = ∫_{−∞}^λ p: used to test the sampler and to bin expected counts.
    pub fn cdf(self, lambda: Nm) -> f64 {
        match self {
            WavelengthSampler::Visible => {
                let (t0, t1) = vis_tanh_ends();
                (((VIS_B * (lambda.clamp(VIS_LO, VIS_HI) - VIS_CENTRE)).tanh() - t0) / (t1 - t0)).clamp(0.0, 1.0)
            }
            WavelengthSampler::Uniform { lo, hi } => ((lambda - lo) / (hi - lo)).clamp(0.0, 1.0),
        }
    }
}

/// The 4 wavelengths one path carries, with their pdfs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeroSample {
    /// λ_j (nm); λ_0 is the hero.
    pub lambda: [Nm; HERO_COUNT],
    /// p(λ_j) (1/nm), each the marginal density of its wavelength.
    pub pdf: [f64; HERO_COUNT],
}

impl HeroSample {
    /// Draws the hero at u and rotates: u_j = u + j/4 (mod 1), λ_j = P⁻¹(u_j). With a uniform
    /// sampler this is Wilkie et al.'s λ_j = λ_min + (λ_h − λ_min + jΛ/4) mod Λ.
    pub fn new(sampler: WavelengthSampler, u: f64) -> Self {
        let lambda = std::array::from_fn(|j| sampler.sample((u + j as f64 / HERO_COUNT as f64).fract()));
        HeroSample { lambda, pdf: lambda.map(|l| sampler.pdf(l)) }
    }

    /// The spectrum's values at the 4 wavelengths.
    pub fn eval(&self, s: &Spectrum) -> [f64; HERO_COUNT] {
        self.lambda.map(|l| s.eval(l))
    }

    /// The estimate (1/4) Σ_j values_j r_k(λ_j)/p_j of ∫ L r_k dλ for K response curves.
    /// A wavelength whose pdf is zero, or whose term is not finite, contributes zero; the
    /// second value counts them (a renderer adds that to its "unevaluable" counter).
    pub fn estimate<const K: usize, S: SpectralValue>(&self, values: [f64; HERO_COUNT], responses: [&S; K]) -> ([f64; K], usize) {
        let mut out = [0.0; K];
        let mut dropped = 0;
        for ((&v, &p), &l) in values.iter().zip(&self.pdf).zip(&self.lambda) {
            let w = v / (p * HERO_COUNT as f64);
            if !(p > 0.0 && w.is_finite()) {
                dropped += 1;
                continue;
            }
            for (o, r) in out.iter_mut().zip(responses) {
                *o += w * r.at(l);
            }
        }
        (out, dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::cie::Observer;
    use crate::spectrum::Outside;
    use rand::{Rng, SeedableRng};
    use statrs::distribution::{ChiSquared, ContinuousCDF};

    /// Pearson's χ² test with cells of expected count < 5 pooled (physics notes §4.1).
    /// Returns the p-value.
    fn chi2_p_value(observed: &[f64], expected: &[f64]) -> f64 {
        let mut cells: Vec<(f64, f64)> = expected.iter().copied().zip(observed.iter().copied()).collect();
        cells.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut pool_e, mut pool_o, mut chi2, mut dof) = (0.0, 0.0, 0.0, 0i64);
        for (e, o) in cells {
            if e == 0.0 {
                assert!(o == 0.0, "a sample fell where the pdf is zero");
            } else if e < 5.0 || pool_e > 0.0 && pool_e < 5.0 {
                pool_e += e;
                pool_o += o;
            } else {
                chi2 += (o - e).powi(2) / e;
                dof += 1;
            }
        }
        if pool_e > 0.0 {
            chi2 += (pool_o - pool_e).powi(2) / pool_e;
            dof += 1;
        }
        dof -= 1;
        assert!(dof > 0);
        1.0 - ChiSquared::new(dof as f64).unwrap().cdf(chi2)
    }

    /// Histogram of `n` draws of `draw` in 100 bins over 350–840 nm, and expected counts from `cdf`.
    fn histogram(n: usize, draw: impl Fn(f64) -> Nm, cdf: impl Fn(Nm) -> f64) -> (Vec<f64>, Vec<f64>) {
        const BINS: usize = 98;
        let (lo, w) = (350.0, 5.0);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut obs = vec![0.0; BINS];
        for _ in 0..n {
            let l = draw(rng.random::<f64>());
            obs[(((l - lo) / w) as usize).min(BINS - 1)] += 1.0;
        }
        let exp = (0..BINS).map(|i| n as f64 * (cdf(lo + (i + 1) as f64 * w) - cdf(lo + i as f64 * w))).collect();
        (obs, exp)
    }

    /// Significance level: a correct sampler fails with probability 1e-4 (and the seed is fixed).
    const ALPHA: f64 = 1e-4;

    #[test]
    fn visible_sampler_passes_chi_square_against_its_pdf() {
        let s = WavelengthSampler::Visible;
        let (obs, exp) = histogram(200_000, |u| s.sample(u), |l| s.cdf(l));
        let p = chi2_p_value(&obs, &exp);
        assert!(p > ALPHA, "p = {p}");
        // The test can fail: a uniform sampler does not have the visible pdf.
        let u = WavelengthSampler::Uniform { lo: 360.0, hi: 830.0 };
        let (obs, exp) = histogram(200_000, |x| u.sample(x), |l| s.cdf(l));
        assert!(chi2_p_value(&obs, &exp) < ALPHA);
    }

    #[test]
    fn visible_pdf_is_its_cdfs_derivative_and_matches_pbrt() {
        let s = WavelengthSampler::Visible;
        for l in [361.0, 400.0, 538.0, 700.0, 829.0] {
            let d = (s.cdf(l + 1e-4) - s.cdf(l - 1e-4)) / 2e-4;
            assert!((d / s.pdf(l) - 1.0).abs() < 1e-6, "{l}");
            let pbrt = 0.0039398042 / (0.0072 * (l - 538.0)).cosh().powi(2);
            assert!((s.pdf(l) / pbrt - 1.0).abs() < 1e-4);
            let pbrt_inv = |u: f64| 538.0 - 138.888889 * (0.85691062 - 1.82750197 * u).atanh();
            let u = s.cdf(l);
            assert!((s.sample(u) - l).abs() < 1e-9 && (pbrt_inv(u) - l).abs() < 0.01);
        }
        assert!((s.sample(0.0) - 360.0).abs() < 1e-9 && (s.sample(1.0) - 830.0).abs() < 1e-9);
        assert_eq!(s.pdf(359.0), 0.0);
    }

    #[test]
    fn hero_wavelengths_are_rotated_and_the_estimate_converges() {
        let h = HeroSample::new(WavelengthSampler::Uniform { lo: 400.0, hi: 800.0 }, 0.9);
        for (l, e) in h.lambda.iter().zip([760.0, 460.0, 560.0, 660.0]) {
            assert!((l - e).abs() < 1e-9, "{:?}", h.lambda);
        }
        // pbrt-v4: importance sampling ȳ with the visible pdf gives ∫ȳ = 106.856895 within 1e-3.
        let cmf = Observer::Cie1931TwoDegree.cmf();
        let one = Spectrum::new(vec![300.0, 900.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        let n = 20_000;
        let mut sum = [0.0; 3];
        for i in 0..n {
            let h = HeroSample::new(WavelengthSampler::Visible, (i as f64 + 0.5) / n as f64 / 4.0);
            let (est, dropped) = h.estimate(h.eval(&one), [&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
            assert_eq!(dropped, 0);
            for k in 0..3 {
                sum[k] += est[k] / n as f64;
            }
        }
        for (k, exact) in [0, 1, 2].map(|k| (k, crate::spectrum::integrate::integrate(&cmf.xyz[k], 360.0, 830.0))) {
            assert!((sum[k] / exact - 1.0).abs() < 1e-3, "{k}: {} vs {exact}", sum[k]);
        }
    }

    #[test]
    fn constant_spectrum_with_100_stratified_wavelengths_gives_xyz_of_one() {
        // pbrt-v4 spectrum_test.cpp: a constant 1 sampled at 100 stratified uniform wavelengths
        // gives XYZ = 1 within 3.5 % once divided by CIE_Y_integral (= 106.856895).
        let cmf = Observer::Cie1931TwoDegree.cmf();
        let one = Spectrum::new(vec![300.0, 900.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        let uniform = WavelengthSampler::Uniform { lo: 360.0, hi: 830.0 };
        let mut xyz = [0.0; 3];
        for i in 0..25 {
            let h = HeroSample::new(uniform, (i as f64 + 0.5) / 100.0);
            let (est, _) = h.estimate(h.eval(&one), [&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
            xyz.iter_mut().zip(est).for_each(|(x, e)| *x += e / 25.0 / 106.856895);
        }
        assert!(xyz.iter().all(|v| (v - 1.0).abs() < 0.035), "{xyz:?}");
    }

    #[test]
    fn unevaluable_wavelengths_are_dropped_and_counted() {
        let h = HeroSample { lambda: [500.0; 4], pdf: [0.0, 1.0, 1.0, f64::MIN_POSITIVE] };
        let one = Spectrum::new(vec![300.0, 900.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        let (est, dropped) = h.estimate([1.0, 1.0, 1.0, f64::MAX], [&one]);
        assert_eq!((est[0], dropped), (0.5, 2));
    }
}
