//! How a sweep's values are spaced: evenly (a linear sweep) or by equal ratios (a log
//! sweep), which decides whether a fit works in the parameter or in its logarithm.

use serde::Serialize;

/// The scale a sweep's values are evenly spaced on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Equal differences: fit in x.
    Linear,
    /// Equal ratios: fit in log₁₀ x.
    Log,
}

impl Spacing {
    /// The spacing of `xs` (any order): log when there are three or more distinct values,
    /// all positive, whose gaps are more nearly equal in log x than in x (the ratio of the
    /// largest gap to the smallest is the measure), so `[1, 10, 100]` and `[50, 100, 180,
    /// 300, 500]` are log sweeps and `[10, 20, 30]` is linear. Detected from the values, so
    /// a list written out is treated like the range that would give it.
    pub fn of(xs: &[f64]) -> Spacing {
        let mut xs: Vec<f64> = xs.to_vec();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        if xs.len() < 3 || xs.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
            return Spacing::Linear;
        }
        let unevenness = |u: Vec<f64>| {
            let gaps: Vec<f64> = u.windows(2).map(|w| w[1] - w[0]).collect();
            gaps.iter().copied().fold(0.0, f64::max) / gaps.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let log = xs.iter().map(|x| x.log10()).collect();
        if unevenness(log) < unevenness(xs) { Spacing::Log } else { Spacing::Linear }
    }

    /// The coordinate the fit works in: x, or log₁₀ x.
    pub fn to_fit(self, x: f64) -> f64 {
        match self {
            Spacing::Linear => x,
            Spacing::Log => x.log10(),
        }
    }

    /// The parameter at fit coordinate `u`.
    pub fn from_fit(self, u: f64) -> f64 {
        match self {
            Spacing::Linear => u,
            Spacing::Log => 10f64.powf(u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sweeps_are_told_from_linear_ones() {
        assert_eq!(Spacing::of(&[1.0, 10.0, 100.0, 1000.0]), Spacing::Log);
        assert_eq!(Spacing::of(&[500.0, 50.0, 180.0, 100.0, 300.0]), Spacing::Log);
        assert_eq!(Spacing::of(&[10.0, 20.0, 30.0]), Spacing::Linear);
        assert_eq!(Spacing::of(&[1.0, 100.0]), Spacing::Linear, "two values have no spacing to tell");
        assert_eq!(Spacing::of(&[-1.0, 10.0, 100.0]), Spacing::Linear, "a log scale needs positive values");
        assert!((Spacing::Log.from_fit(Spacing::Log.to_fit(180.0)) - 180.0).abs() < 1e-12);
    }
}
