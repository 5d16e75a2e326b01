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
            ResponseCurve::Polynomial { .. } | ResponseCurve::Table { .. } => bisect(|v| self.to_linear(v), x),
        }
    }

    /// RMS difference of two inverse responses over code values 0.05 … 0.95 (physics notes
    /// §5.4's measure, in units of the clipping signal).
    pub fn rms_difference(&self, other: &ResponseCurve) -> f64 {
        let n = 91;
        let sum: f64 = (0..n).map(|i| 0.05 + 0.9 * i as f64 / (n - 1) as f64).map(|v| (self.to_linear(v) - other.to_linear(v)).powi(2)).sum();
        (sum / n as f64).sqrt()
    }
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
        ]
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
    }
}
