//! Radiometric response curves (physics notes §5.4): how a code value v ∈ [0, 1] (1 = the
//! largest code) relates to the linear signal x ∈ [0, 1] (1 = the signal that reaches the
//! largest code). `to_linear` is the inverse response applied to every photograph the
//! study compares; `from_linear` is the camera's forward curve, used to make synthetic
//! photographs.

use serde::{Deserialize, Serialize};

/// A response curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ResponseCurve {
    /// Linear (raw, EXR): x = (v − black) / (saturation − black), clamped to [0, 1].
    Linear {
        /// Code value of zero light.
        black: f64,
        /// Code value at which the sensor clips.
        saturation: f64,
    },
    /// The sRGB transfer function (IEC 61966-2-1).
    Srgb,
    /// A pure power law, v = x^(1/γ).
    Gamma {
        /// γ (2.2 for the usual display gamma).
        gamma: f64,
    },
    /// A filmic S-curve (synthetic photographs): a power law u = x^(1/γ) followed by the
    /// contrast curve v = u − α sin(2πu)/(2π), which flattens toe and shoulder (slope 1 − α)
    /// and steepens the mid-tones (slope 1 + α); 0 ≤ α < 1 keeps it strictly increasing.
    SCurve {
        /// γ of the power law.
        gamma: f64,
        /// α, the contrast.
        contrast: f64,
    },
    /// The Mitsunaga–Nayar inverse response x = Σ_{n=1}^{N} c_n v^n with Σ c_n = 1.
    Polynomial {
        /// c_1 … c_N.
        coefficients: Vec<f64>,
    },
    /// An inverse response tabulated at equally spaced code values 0, 1/(n−1), …, 1, linear
    /// between them (from a Debevec–Malik bracket).
    Table {
        /// x at each code value, non-decreasing, last value 1.
        linear: Vec<f64>,
    },
    /// A monotone cubic B-spline x = Σ_j c_j B_j(v) on m intervals whose knots are (i/m)²,
    /// i = 0 … m (uniform in √v, so the dark codes, where x falls like v^2.4, get fine knots):
    /// m + 3 coefficients, c_0 = 0, c_last = 1, non-decreasing, hence x(0) = 0, x(1) = 1 and
    /// x monotone ([`spline_basis`]; from every patch, [`super::joint_response`]).
    Spline {
        /// c_0 … c_{m+2}.
        coefficients: Vec<f64>,
    },
}

impl ResponseCurve {
    /// Checks the curve's parameters; `what` says where it came from in the error.
    pub fn validate(&self) -> anyhow::Result<()> {
        match self {
            ResponseCurve::Linear { black, saturation } => anyhow::ensure!(
                black.is_finite() && saturation.is_finite() && *black >= 0.0 && saturation > black,
                "linear response needs 0 ≤ black < saturation (code values: 1 is the largest code of an integer file; EXR values as stored), got black {black}, saturation {saturation}"
            ),
            ResponseCurve::Srgb => {}
            ResponseCurve::Gamma { gamma } => anyhow::ensure!(gamma.is_finite() && *gamma > 0.0, "gamma must be positive, got {gamma}"),
            ResponseCurve::SCurve { gamma, contrast } => anyhow::ensure!(
                gamma.is_finite() && *gamma > 0.0 && (0.0..1.0).contains(contrast),
                "S-curve needs gamma > 0 and 0 ≤ contrast < 1, got gamma {gamma}, contrast {contrast}"
            ),
            ResponseCurve::Polynomial { coefficients } => anyhow::ensure!(
                !coefficients.is_empty() && coefficients.iter().all(|c| c.is_finite()),
                "polynomial response needs finite coefficients"
            ),
            ResponseCurve::Table { linear } => anyhow::ensure!(
                linear.len() >= 2 && linear.windows(2).all(|w| w[1] >= w[0]) && linear.iter().all(|x| x.is_finite()),
                "tabulated response needs two or more finite, non-decreasing values"
            ),
            ResponseCurve::Spline { coefficients } => anyhow::ensure!(
                coefficients.len() >= 4
                    && coefficients.iter().all(|c| c.is_finite())
                    && coefficients.windows(2).all(|w| w[1] >= w[0])
                    && coefficients[0] == 0.0
                    && coefficients[coefficients.len() - 1] == 1.0,
                "spline response needs four or more finite, non-decreasing coefficients from 0 to 1, got {coefficients:?}"
            ),
        }
        Ok(())
    }

    /// The inverse response: linear signal of code value `v` (clamped to [0, 1] first, except
    /// for a linear response, whose saturation may lie above 1 in an EXR file).
    pub fn to_linear(&self, v: f64) -> f64 {
        let u = v.clamp(0.0, 1.0);
        match self {
            ResponseCurve::Linear { black, saturation } => ((v - black) / (saturation - black)).clamp(0.0, 1.0),
            ResponseCurve::Srgb => {
                if u <= 0.04045 { u / 12.92 } else { ((u + 0.055) / 1.055).powf(2.4) }
            }
            ResponseCurve::Gamma { gamma } => u.powf(*gamma),
            ResponseCurve::SCurve { .. } => bisect(|x| self.from_linear(x), u),
            ResponseCurve::Polynomial { coefficients } => coefficients.iter().rev().fold(0.0, |acc, c| (acc + c) * u),
            ResponseCurve::Table { linear } => {
                let t = u * (linear.len() - 1) as f64;
                let i = (t.floor() as usize).min(linear.len() - 2);
                linear[i] + (t - i as f64) * (linear[i + 1] - linear[i])
            }
            ResponseCurve::Spline { coefficients } => spline_basis(coefficients.len() - 3, u).iter().zip(coefficients).map(|(b, c)| b * c).sum(),
        }
    }

    /// The forward response: code value of linear signal `x` (clamped to [0, 1] first).
    /// Closed form where one exists, else bisection on the monotone inverse.
    pub fn from_linear(&self, x: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        match self {
            ResponseCurve::Linear { black, saturation } => black + x * (saturation - black),
            ResponseCurve::Srgb => {
                if x <= 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
            }
            ResponseCurve::Gamma { gamma } => x.powf(1.0 / gamma),
            ResponseCurve::SCurve { gamma, contrast } => {
                let u = x.powf(1.0 / gamma);
                u - contrast * (std::f64::consts::TAU * u).sin() / std::f64::consts::TAU
            }
            ResponseCurve::Polynomial { .. } | ResponseCurve::Table { .. } | ResponseCurve::Spline { .. } => bisect(|v| self.to_linear(v), x),
        }
    }

    /// RMS difference of two inverse responses over code values 0.05 … 0.95 (physics notes
    /// §5.4's measure, in units of the clipping signal).
    pub fn rms_difference(&self, other: &ResponseCurve) -> f64 {
        let n = 91;
        let sum: f64 = (0..n).map(|i| 0.05 + 0.9 * i as f64 / (n - 1) as f64).map(|v| (self.to_linear(v) - other.to_linear(v)).powi(2)).sum();
        (sum / n as f64).sqrt()
    }

    /// The largest relative difference of two inverse responses over code values 0.05 … 0.95
    /// once one is scaled onto the other: with q(v) = x_self(v)/x_other(v) and the minimax
    /// scale k = 2/(max q + min q), max |k q − 1| = (max q − min q)/(max q + min q). A scale is
    /// no error: exposure and lamp power are relative, so the sensitivities absorb it, and
    /// x(1) = 1 is extrapolated above the brightest patch. Infinite where one curve is zero
    /// and the other is not.
    pub fn relative_difference(&self, other: &ResponseCurve) -> f64 {
        self.relative_difference_over(other, 0.05, 0.95)
    }

    /// [`ResponseCurve::relative_difference`] over codes `lo` … `hi` (91 codes).
    pub fn relative_difference_over(&self, other: &ResponseCurve, lo: f64, hi: f64) -> f64 {
        let q: Vec<f64> = (0..91).map(|i| lo + (hi - lo) * i as f64 / 90.0).map(|v| self.to_linear(v) / other.to_linear(v)).collect();
        let (lo, hi) = q.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| (lo.min(*q), hi.max(*q)));
        if lo > 0.0 && hi.is_finite() { (hi - lo) / (hi + lo) } else { f64::INFINITY }
    }
}

/// Values at code `v` (clamped to [0, 1]) of the m + 3 clamped cubic B-splines on the knots
/// (i/m)², i = 0 … m ([`ResponseCurve::Spline`]), by the Cox–de Boor recursion (de Boor
/// 1978, "A practical guide to splines", ch. IX); they are non-negative and sum to 1.
pub fn spline_basis(m: usize, v: f64) -> Vec<f64> {
    let v = v.clamp(0.0, 1.0);
    let mut t = vec![0.0; 3];
    t.extend((0..=m).map(|i| (i as f64 / m as f64).powi(2)));
    t.extend([1.0; 3]);
    // Degree 0: the indicator of the knot span holding v; v = 1 belongs to the last one.
    let last = t.len() - 5;
    let mut b: Vec<f64> = (0..t.len() - 1).map(|i| if (t[i] <= v && v < t[i + 1]) || (v >= 1.0 && i == last) { 1.0 } else { 0.0 }).collect();
    let ratio = |num: f64, den: f64| if den > 0.0 { num / den } else { 0.0 };
    for d in 1..=3 {
        b = (0..b.len() - 1).map(|i| ratio(v - t[i], t[i + d] - t[i]) * b[i] + ratio(t[i + d + 1] - v, t[i + d + 1] - t[i + 1]) * b[i + 1]).collect();
    }
    b
}

/// The t ∈ [0, 1] with f(t) = y for a non-decreasing f with f(0) = 0, f(1) = 1 (60 halvings,
/// below f64 resolution).
fn bisect(f: impl Fn(f64) -> f64, y: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < y { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curves() -> Vec<ResponseCurve> {
        vec![
            ResponseCurve::Linear { black: 0.05, saturation: 0.9 },
            ResponseCurve::Srgb,
            ResponseCurve::Gamma { gamma: 2.2 },
            ResponseCurve::SCurve { gamma: 2.2, contrast: 0.5 },
            ResponseCurve::Polynomial { coefficients: vec![0.2, 0.5, 0.3] },
            ResponseCurve::Table { linear: vec![0.0, 0.1, 0.4, 1.0] },
            ResponseCurve::Spline { coefficients: vec![0.0, 0.0, 0.02, 0.1, 0.3, 0.6, 1.0] },
        ]
    }

    /// The basis is a partition of unity with non-negative members, so non-decreasing
    /// coefficients from 0 to 1 give a curve from 0 to 1; and it reproduces a straight line
    /// (the coefficients of x = v are the Greville abscissae, the means of three knots).
    #[test]
    fn the_spline_basis_sums_to_one_and_reproduces_a_line() {
        for m in [2, 5, 8] {
            let mut t = vec![0.0; 3];
            t.extend((0..=m).map(|i| (i as f64 / m as f64).powi(2)));
            t.extend([1.0; 3]);
            let greville: Vec<f64> = (0..m + 3).map(|j| (t[j + 1] + t[j + 2] + t[j + 3]) / 3.0).collect();
            let line = ResponseCurve::Spline { coefficients: greville };
            line.validate().unwrap();
            for i in 0..=100 {
                let v = i as f64 / 100.0;
                let b = spline_basis(m, v);
                assert_eq!(b.len(), m + 3);
                assert!(b.iter().all(|x| *x >= 0.0) && (b.iter().sum::<f64>() - 1.0).abs() < 1e-12, "m {m}, v {v}: {b:?}");
                assert!((line.to_linear(v) - v).abs() < 1e-12, "m {m}, v {v}: {}", line.to_linear(v));
            }
        }
    }

    #[test]
    fn the_relative_difference_ignores_a_scale_and_sees_a_shape() {
        let s = ResponseCurve::Srgb;
        let half = ResponseCurve::Table { linear: (0..=1000).map(|i| 0.5 * s.to_linear(i as f64 / 1000.0)).collect() };
        assert!(half.relative_difference(&s) < 1e-3, "{}", half.relative_difference(&s));
        // γ 2.2 against γ 2.4: the ratio v^−0.2 runs from 1.82 to 1.01 over 0.05 … 0.95.
        let d = ResponseCurve::Gamma { gamma: 2.2 }.relative_difference(&ResponseCurve::Gamma { gamma: 2.4 });
        let (hi, lo) = (0.05f64.powf(-0.2), 0.95f64.powf(-0.2));
        assert!((d - (hi - lo) / (hi + lo)).abs() < 1e-12, "{d}");
    }

    #[test]
    fn forward_and_inverse_are_inverse_and_monotone() {
        for curve in curves() {
            curve.validate().unwrap();
            let mut last = -1.0;
            for i in 0..=200 {
                let x = i as f64 / 200.0;
                let v = curve.from_linear(x);
                assert!(v >= last - 1e-12, "{curve:?} not monotone at {x}");
                last = v;
                assert!((curve.to_linear(v) - x).abs() < 1e-9, "{curve:?}: x {x} → v {v} → {}", curve.to_linear(v));
            }
            assert!((curve.to_linear(0.0)).abs() < 1e-12 && (curve.to_linear(1.0) - 1.0).abs() < 1e-12, "{curve:?} end points");
        }
    }

    #[test]
    fn srgb_matches_the_standard_at_known_points() {
        // IEC 61966-2-1: code 0.5 ↔ 0.21404, the linear segment below 0.04045.
        assert!((ResponseCurve::Srgb.to_linear(0.5) - 0.214_041).abs() < 1e-6);
        assert!((ResponseCurve::Srgb.to_linear(0.04) - 0.04 / 12.92).abs() < 1e-12);
        // The two branches meet: continuity at the break point.
        let s = ResponseCurve::Srgb;
        assert!((s.from_linear(0.0031308) - 0.04045).abs() < 1e-5);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(ResponseCurve::Linear { black: 0.5, saturation: 0.4 }.validate().is_err());
        assert!(ResponseCurve::Gamma { gamma: 0.0 }.validate().is_err());
        assert!(ResponseCurve::Table { linear: vec![0.0, 0.5, 0.4] }.validate().is_err());
        assert!(ResponseCurve::SCurve { gamma: 2.2, contrast: 1.0 }.validate().is_err());
        assert!(ResponseCurve::Spline { coefficients: vec![0.0, 0.5, 0.4, 1.0] }.validate().is_err());
        assert!(ResponseCurve::Spline { coefficients: vec![0.0, 0.5, 0.9, 0.95] }.validate().is_err());
    }
}
