//! Fitting a swept model parameter to a comparison metric: from the metric's values over the
//! sweep's grid, the best grid point, a refined best between grid points and an uncertainty
//! from the metric's Monte Carlo noise.
//!
//! Library code only: it sees numbers (parameter values, metric values, each metric's noise
//! standard deviation), not stages, manifests or files. The report (`crate::stages::report`)
//! gathers those from the sweep's compare stages and calls [`curve::fit`] for one swept
//! parameter or [`map::fit`] for two.
//!
//! Every fit minimises: a metric that is better when higher (SSIM) is passed negated.

pub mod curve;
pub mod map;
pub mod spacing;

pub use curve::{CurveFit, Refinement, Sample};
pub use map::{MapFit, MetricMap};
pub use spacing::Spacing;

use serde::Serialize;

/// A 68 % interval of a fitted parameter, in the parameter's own units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// Its lower end.
    pub low: f64,
    /// Its upper end.
    pub high: f64,
}

impl Interval {
    /// Whether `x` is within the interval, ends included.
    pub fn contains(&self, x: f64) -> bool {
        self.low <= x && x <= self.high
    }
}
