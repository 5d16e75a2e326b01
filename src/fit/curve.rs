//! The fit of one swept parameter: the best grid point, refined by a parabola, with a 68 %
//! interval from the metric's Monte Carlo noise.
//!
//! # Method
//!
//! 1. **Coordinate.** The fit works in u = x, or u = log₁₀ x when the sweep is log-spaced
//!    ([`Spacing::of`]), since a metric near its minimum is then closer to quadratic in u.
//! 2. **Grid best.** The point of lowest metric value (the first one on a tie).
//! 3. **Refined best.** The vertex of the parabola through the grid best and its two
//!    neighbours (successive parabolic interpolation, Numerical Recipes 3rd ed. eq. 10.3.1):
//!    u* = b − ½ [(b − a)² (f_b − f_c) − (b − c)² (f_b − f_a)] / [(b − a)(f_b − f_c) − (b −
//!    c)(f_b − f_a)]. Since f_b is below f_a (the first of equal values is the best) and not
//!    above f_c, the denominator is negative, the parabola opens upward and u* lies between
//!    a and c: it cannot open downward or be flat. It falls back to the grid best, and says
//!    why ([`Refinement`]), when the best is at an end of the sweep (no neighbour on one
//!    side: the minimum may lie beyond it) or when there is one point.
//! 4. **Uncertainty.** A parametric bootstrap over the Monte Carlo noise: [`TRIALS`] times,
//!    every point's metric is moved by its noise standard deviation times a standard normal
//!    draw (seeded, so a fit is reproducible) and steps 2–3 are repeated; the interval runs
//!    from the 15.87th to the 84.13th percentile of the trials' refined bests (the ±1σ
//!    quantiles of a normal, a 68.27 % interval), mapped back to x. Zero noise gives a
//!    zero-width interval. The noise is each metric's noise-floor standard deviation
//!    (`crate::compare::noise`), the spread of the metric over renders that differ only by
//!    their sampling noise.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::Serialize;

use super::{Interval, Spacing};
use crate::calibrate::synth::normal;

/// Noisy refits behind the interval.
pub const TRIALS: usize = 1000;

/// The seed of the trials' draws.
const SEED: u64 = 0xf17_5eed;

/// The ±1σ quantiles of a standard normal: Φ(−1) and Φ(1).
const QUANTILES: [f64; 2] = [0.158_655_253_931_457, 0.841_344_746_068_543];

/// One sweep point as the fit sees it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// The parameter's value.
    pub x: f64,
    /// The metric's value (lower is better).
    pub value: f64,
    /// The metric's Monte Carlo noise: its standard deviation over renders that differ only
    /// by sampling noise (0 when not known).
    pub noise: f64,
}

/// How the refined best was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Refinement {
    /// The vertex of the parabola through the grid best and its neighbours.
    Parabola,
    /// The grid best, which is at an end of the sweep: the minimum may lie beyond it.
    Edge,
    /// The grid best: the sweep has one point.
    Single,
}

impl Refinement {
    /// What the refinement means, for a report.
    pub fn describe(self) -> &'static str {
        match self {
            Refinement::Parabola => "the vertex of the parabola through the best grid point and its two neighbours",
            Refinement::Edge => "the best grid point, at an end of the sweep: the minimum may lie beyond it, so extend the sweep",
            Refinement::Single => "the only grid point",
        }
    }
}

/// The fit of one swept parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurveFit {
    /// The scale the fit worked on.
    pub spacing: Spacing,
    /// The best grid point's parameter value.
    pub grid_best: f64,
    /// Its metric value.
    pub grid_value: f64,
    /// The refined best parameter value.
    pub best: f64,
    /// How `best` was found.
    pub refinement: Refinement,
    /// The 68 % interval of `best` from the metric's noise.
    pub uncertainty: Interval,
}

/// Fits `samples` (any order; each x once, every number finite, noise ≥ 0) by the method of
/// the module documentation.
pub fn fit(samples: &[Sample]) -> anyhow::Result<CurveFit> {
    anyhow::ensure!(!samples.is_empty(), "no sweep point has a value of the metric to fit");
    if let Some(s) = samples.iter().find(|s| !(s.x.is_finite() && s.value.is_finite() && s.noise.is_finite() && s.noise >= 0.0)) {
        anyhow::bail!("the sweep point at {} has metric {} ± {}: a fit needs finite values and a noise ≥ 0", s.x, s.value, s.noise);
    }
    let mut sorted = samples.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x));
    if let Some(w) = sorted.windows(2).find(|w| w[0].x == w[1].x) {
        anyhow::bail!("the parameter takes the value {} at two sweep points; a fit needs each value once", w[0].x);
    }
    let spacing = Spacing::of(&sorted.iter().map(|s| s.x).collect::<Vec<_>>());
    let u: Vec<f64> = sorted.iter().map(|s| spacing.to_fit(s.x)).collect();
    let values: Vec<f64> = sorted.iter().map(|s| s.value).collect();
    let (grid, best, refinement) = refine(&u, &values);
    let mut rng = Pcg64::seed_from_u64(SEED);
    let mut trials: Vec<f64> = (0..TRIALS)
        .map(|_| {
            let noisy: Vec<f64> = sorted.iter().map(|s| s.value + s.noise * normal(&mut rng)).collect();
            refine(&u, &noisy).1
        })
        .collect();
    trials.sort_by(f64::total_cmp);
    let [low, high] = QUANTILES.map(|q| spacing.from_fit(quantile(&trials, q)));
    Ok(CurveFit {
        spacing,
        grid_best: sorted[grid].x,
        grid_value: sorted[grid].value,
        best: spacing.from_fit(best),
        refinement,
        uncertainty: Interval { low: low.min(high), high: low.max(high) },
    })
}

/// The grid best's index, the refined best (in u) and how it was found, for values `f` at
/// ascending coordinates `u`.
fn refine(u: &[f64], f: &[f64]) -> (usize, f64, Refinement) {
    let i = (0..f.len()).fold(0, |best, j| if f[j] < f[best] { j } else { best });
    if f.len() == 1 {
        return (i, u[i], Refinement::Single);
    }
    if i == 0 || i == f.len() - 1 {
        return (i, u[i], Refinement::Edge);
    }
    let (a, b, c) = (u[i - 1], u[i], u[i + 1]);
    let (fa, fb, fc) = (f[i - 1], f[i], f[i + 1]);
    let numerator = (b - a).powi(2) * (fb - fc) - (b - c).powi(2) * (fb - fa);
    let denominator = (b - a) * (fb - fc) - (b - c) * (fb - fa);
    // fb < fa and fb ≤ fc, so the denominator is negative (see the module doc); the clamp
    // only keeps rounding inside [a, c].
    (i, (b - 0.5 * numerator / denominator).clamp(a, c), Refinement::Parabola)
}

/// The `q` quantile of ascending `sorted` (linear between order statistics).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = q * (sorted.len() - 1) as f64;
    let (k, t) = (at.floor() as usize, at.fract());
    if k + 1 < sorted.len() { sorted[k] + t * (sorted[k + 1] - sorted[k]) } else { sorted[k] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use statrs::distribution::{Binomial, DiscreteCDF};

    fn samples(xs: &[f64], f: impl Fn(f64) -> f64, noise: f64) -> Vec<Sample> {
        xs.iter().map(|&x| Sample { x, value: f(x), noise }).collect()
    }

    #[test]
    fn a_parabola_gives_its_vertex_exactly() {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let fit = fit(&samples(&xs, |x| 3.0 * (x - 2.3).powi(2) + 0.5, 0.0)).unwrap();
        assert_eq!((fit.spacing, fit.refinement, fit.grid_best), (Spacing::Linear, Refinement::Parabola, 2.0));
        assert!((fit.best - 2.3).abs() < 1e-12, "{}", fit.best);
        assert_eq!(fit.uncertainty, Interval { low: fit.best, high: fit.best }, "zero noise, zero width");
    }

    #[test]
    fn a_log_sweep_is_fitted_in_log_x() {
        // Quadratic in log₁₀ x around x = 180, on a log range 10 … 10,000 in 7 steps.
        let xs: Vec<f64> = (0..7).map(|i| 10f64 * 1000f64.powf(i as f64 / 6.0)).collect();
        let truth = 180f64;
        let fit = fit(&samples(&xs, |x| (x.log10() - truth.log10()).powi(2), 0.0)).unwrap();
        assert_eq!((fit.spacing, fit.refinement), (Spacing::Log, Refinement::Parabola));
        assert!((fit.best / truth - 1.0).abs() < 1e-9, "{}", fit.best);
    }

    #[test]
    fn a_minimum_at_an_end_or_flat_falls_back_to_the_grid_and_says_so() {
        let xs = [1.0, 2.0, 3.0, 4.0];
        let fit_edge = fit(&samples(&xs, |x| x, 0.1)).unwrap();
        assert_eq!((fit_edge.refinement, fit_edge.best, fit_edge.grid_best), (Refinement::Edge, 1.0, 1.0));
        let right = fit(&samples(&xs, |x| -x, 0.0)).unwrap();
        assert_eq!((right.refinement, right.best), (Refinement::Edge, 4.0));
        let flat = fit(&samples(&xs, |_| 1.0, 0.0)).unwrap();
        assert_eq!((flat.refinement, flat.best), (Refinement::Edge, 1.0), "the first of equal values is the best, here at the end");
        let two = fit(&samples(&xs, |x| if x > 1.5 && x < 3.5 { 1.0 } else { 2.0 }, 0.0)).unwrap();
        assert_eq!((two.refinement, two.best), (Refinement::Parabola, 2.5), "two equal minima: the vertex between them");
        let single = fit(&samples(&[7.0], |_| 1.0, 0.3)).unwrap();
        assert_eq!((single.refinement, single.best, single.uncertainty), (Refinement::Single, 7.0, Interval { low: 7.0, high: 7.0 }));
    }

    #[test]
    fn bad_samples_are_refused_with_the_reason() {
        assert!(fit(&[]).unwrap_err().to_string().contains("no sweep point"));
        let nan = [Sample { x: 1.0, value: f64::NAN, noise: 0.0 }];
        assert!(fit(&nan).unwrap_err().to_string().contains("finite"));
        let twice = samples(&[1.0, 2.0, 1.0], |x| x, 0.0);
        assert!(fit(&twice).unwrap_err().to_string().contains("two sweep points"));
    }

    /// The 68 % interval covers a hidden vertex about 68 % of the time. Each of `N` fits sees
    /// a parabola of known vertex on a 7-point grid with Gaussian noise of the σ it is told;
    /// the count that covers it is Binomial(N, p). Noise small against the curvature keeps
    /// the vertex nearly linear in the noise, where the bootstrap's interval is exact, so p
    /// should be 0.6827 up to the percentiles' own sampling error (about 0.003 with 1000
    /// trials). The test fails when the two-sided binomial p-value of the count under p =
    /// 0.6827 is below 1e-4 (significance level 1e-4: a correct interval fails once in 10^4
    /// seeds). An interval half as wide (a planted bug) is rejected by the same test.
    #[test]
    fn the_interval_covers_the_truth_in_68_percent_of_noisy_fits() {
        const N: u64 = 2000;
        let xs: Vec<f64> = (0..7).map(f64::from).collect();
        let sigma = 0.05;
        let mut rng = Pcg64::seed_from_u64(12);
        let (mut covered, mut covered_half) = (0, 0);
        for _ in 0..N {
            let truth = 2.5 + rand::Rng::random::<f64>(&mut rng);
            let observed: Vec<Sample> = xs.iter().map(|&x| Sample { x, value: (x - truth).powi(2) + sigma * normal(&mut rng), noise: sigma }).collect();
            let f = fit(&observed).unwrap();
            covered += u64::from(f.uncertainty.contains(truth));
            let half = (f.uncertainty.high - f.uncertainty.low) / 4.0;
            covered_half += u64::from((f.best - half..=f.best + half).contains(&truth));
        }
        let p_value = |k: u64| {
            let b = Binomial::new(0.6827, N).unwrap();
            (2.0 * b.cdf(k).min(1.0 - b.cdf(k.saturating_sub(1)))).min(1.0)
        };
        eprintln!("covered {covered} of {N} (p = {:.3}); half-width interval {covered_half} (p = {:.2e})", p_value(covered), p_value(covered_half));
        assert!(p_value(covered) > 1e-4, "{covered} of {N}");
        assert!(p_value(covered_half) < 1e-4, "the planted bug is caught: {covered_half} of {N}");
    }
}
