//! Tabulated spectra: values at arbitrary, strictly increasing wavelengths with
//! piecewise-linear interpolation between them.

use serde::{Deserialize, Serialize};

/// A wavelength in nanometres. Every wavelength in photomatch is in nm.
pub type Nm = f64;

/// What a spectrum is worth outside its tabulated range. There is no default: each use
/// states its rule, because silently extending a lamp or a camera curve changes results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outside {
    /// Zero outside the table (emission lines, camera sensitivities).
    Zero,
    /// The nearest end value (reflectances measured over a shorter range than needed).
    Hold,
}

/// Why a table of samples is not a valid spectrum. `index` counts samples from 0.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    /// Interpolation needs two points at least.
    #[error("a spectrum needs at least 2 samples, got {0}")]
    TooFewPoints(usize),
    /// Wavelengths and values have different lengths.
    #[error("{wavelengths} wavelengths but {values} values")]
    LengthMismatch {
        /// Number of wavelengths given.
        wavelengths: usize,
        /// Number of values given.
        values: usize,
    },
    /// Wavelengths must strictly increase (a duplicate is an error too).
    #[error("wavelength {wavelength} nm at sample {index} does not increase on the one before it")]
    NotIncreasing {
        /// Sample index.
        index: usize,
        /// The offending wavelength.
        wavelength: Nm,
    },
    /// A wavelength or value is NaN or infinite.
    #[error("sample {index} is not a finite number")]
    NotFinite {
        /// Sample index.
        index: usize,
    },
    /// A wavelength is zero or negative.
    #[error("wavelength {wavelength} nm at sample {index} is not positive")]
    NonPositiveWavelength {
        /// Sample index.
        index: usize,
        /// The offending wavelength.
        wavelength: Nm,
    },
}

/// A spectral quantity (radiance, reflectance, sensitivity, ...) tabulated at strictly
/// increasing wavelengths and linear between them. The unit of the values is the caller's
/// (it is said where a spectrum is made); the wavelength unit is nm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    wavelengths: Vec<Nm>,
    values: Vec<f64>,
    outside: Outside,
}

impl Spectrum {
    /// Builds a spectrum, checking that there are two samples or more, that wavelengths are
    /// positive and strictly increasing, and that everything is finite.
    pub fn new(wavelengths: Vec<Nm>, values: Vec<f64>, outside: Outside) -> Result<Self, SpectrumError> {
        if wavelengths.len() != values.len() {
            return Err(SpectrumError::LengthMismatch { wavelengths: wavelengths.len(), values: values.len() });
        }
        if wavelengths.len() < 2 {
            return Err(SpectrumError::TooFewPoints(wavelengths.len()));
        }
        for (index, (&w, &v)) in wavelengths.iter().zip(&values).enumerate() {
            if !w.is_finite() || !v.is_finite() {
                return Err(SpectrumError::NotFinite { index });
            }
            if w <= 0.0 {
                return Err(SpectrumError::NonPositiveWavelength { index, wavelength: w });
            }
            if index > 0 && w <= wavelengths[index - 1] {
                return Err(SpectrumError::NotIncreasing { index, wavelength: w });
            }
        }
        Ok(Spectrum { wavelengths, values, outside })
    }

    /// Samples `f` at `wavelengths`.
    pub fn from_fn(wavelengths: Vec<Nm>, outside: Outside, f: impl Fn(Nm) -> f64) -> Result<Self, SpectrumError> {
        let values = wavelengths.iter().map(|&w| f(w)).collect();
        Spectrum::new(wavelengths, values, outside)
    }

    /// The tabulated wavelengths (nm), strictly increasing.
    pub fn wavelengths(&self) -> &[Nm] {
        &self.wavelengths
    }

    /// The tabulated values, one per wavelength.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The rule outside the tabulated range.
    pub fn outside(&self) -> Outside {
        self.outside
    }

    /// The same table with another rule outside its range.
    pub fn with_outside(mut self, outside: Outside) -> Self {
        self.outside = outside;
        self
    }

    /// First and last tabulated wavelength (nm).
    pub fn range(&self) -> (Nm, Nm) {
        (self.wavelengths[0], self.wavelengths[self.wavelengths.len() - 1])
    }

    /// The value at `lambda`: linear between samples, and by the `Outside` rule beyond them.
    pub fn eval(&self, lambda: Nm) -> f64 {
        let (lo, hi) = self.range();
        if lambda < lo || lambda > hi {
            return match self.outside {
                Outside::Zero => 0.0,
                Outside::Hold if lambda < lo => self.values[0],
                Outside::Hold => self.values[self.values.len() - 1],
            };
        }
        let i = self.segment(lambda) + 1;
        let (w0, w1) = (self.wavelengths[i - 1], self.wavelengths[i]);
        let (v0, v1) = (self.values[i - 1], self.values[i]);
        let t = (lambda - w0) / (w1 - w0);
        v0 + t * (v1 - v0)
    }

    /// The segment [s, s+1] of the table that `eval` interpolates in at `lambda`: the one
    /// whose left sample is the last at or below `lambda`, clamped to the table's segments.
    pub(crate) fn segment(&self, lambda: Nm) -> usize {
        self.wavelengths.partition_point(|&w| w <= lambda).clamp(1, self.wavelengths.len() - 1) - 1
    }

    /// [`Spectrum::eval`] for a non-decreasing sequence of wavelengths: `cursor` (start it
    /// at 0) remembers the segment, so a sweep over sorted wavelengths costs O(1) per call
    /// instead of a binary search. Gives the same values as `eval`.
    pub(crate) fn eval_sweep(&self, lambda: Nm, cursor: &mut usize) -> f64 {
        let (lo, hi) = self.range();
        if lambda < lo || lambda > hi {
            return self.eval(lambda);
        }
        let w = &self.wavelengths;
        while *cursor + 2 < w.len() && w[*cursor + 1] <= lambda {
            *cursor += 1;
        }
        let i = *cursor;
        let t = (lambda - w[i]) / (w[i + 1] - w[i]);
        self.values[i] + t * (self.values[i + 1] - self.values[i])
    }

    /// Every value multiplied by `k`.
    pub fn scaled(&self, k: f64) -> Self {
        Spectrum { values: self.values.iter().map(|v| v * k).collect(), ..self.clone() }
    }

    /// The largest tabulated value.
    pub fn max_value(&self) -> f64 {
        self.values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Spectrum {
        Spectrum::new(vec![400.0, 500.0, 700.0], vec![0.0, 1.0, 3.0], Outside::Zero).unwrap()
    }

    #[test]
    fn interpolates_linearly_and_hits_samples() {
        let s = ramp();
        assert_eq!(s.eval(400.0), 0.0);
        assert_eq!(s.eval(500.0), 1.0);
        assert_eq!(s.eval(700.0), 3.0);
        assert!((s.eval(450.0) - 0.5).abs() < 1e-12);
        assert!((s.eval(600.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn outside_rule_is_applied() {
        let s = ramp();
        assert_eq!(s.eval(399.0), 0.0);
        assert_eq!(s.eval(800.0), 0.0);
        let h = s.with_outside(Outside::Hold);
        assert_eq!(h.eval(300.0), 0.0);
        assert_eq!(h.eval(800.0), 3.0);
    }

    #[test]
    fn sweeping_evaluation_matches_eval() {
        let s = ramp().with_outside(Outside::Hold);
        let mut cursor = 0;
        for i in 0..=500 {
            let l = 350.0 + f64::from(i);
            assert_eq!(s.eval_sweep(l, &mut cursor), s.eval(l), "{l}");
        }
    }

    #[test]
    fn rejects_bad_tables() {
        use SpectrumError::*;
        assert_eq!(Spectrum::new(vec![500.0], vec![1.0], Outside::Zero), Err(TooFewPoints(1)));
        assert!(matches!(Spectrum::new(vec![500.0, 500.0], vec![1.0, 2.0], Outside::Zero), Err(NotIncreasing { index: 1, .. })));
        assert!(matches!(Spectrum::new(vec![500.0, 400.0], vec![1.0, 2.0], Outside::Zero), Err(NotIncreasing { index: 1, .. })));
        assert!(matches!(Spectrum::new(vec![400.0, 500.0], vec![f64::NAN, 2.0], Outside::Zero), Err(NotFinite { index: 0 })));
        assert!(matches!(Spectrum::new(vec![0.0, 500.0], vec![1.0, 2.0], Outside::Zero), Err(NonPositiveWavelength { index: 0, .. })));
        assert!(matches!(Spectrum::new(vec![400.0, 500.0], vec![1.0], Outside::Zero), Err(LengthMismatch { .. })));
    }
}
