//! O(1) evaluation of a tabulated spectrum at arbitrary wavelengths, for renderers that
//! evaluate every spectrum a path meets at the path's own wavelengths (hero sampling).
//!
//! [`Spectrum::eval`] finds the table segment by binary search. Here a uniform grid of as
//! many cells as the table has samples records, per cell, the segment holding the start of
//! the cell before it; evaluation starts there and walks forward (`Spectrum::eval_sweep`),
//! usually zero or one step. Starting one cell early means the rounding of the cell index
//! can never start the walk past the wavelength's segment, so the values are exactly
//! `Spectrum::eval`'s, bit for bit.

use super::tabulated::{Nm, Spectrum};

/// Anything with a value at each wavelength: a [`Spectrum`], or an [`IndexedSpectrum`] where
/// speed matters.
pub trait SpectralValue {
    /// The value at `lambda`.
    fn at(&self, lambda: Nm) -> f64;
}

impl SpectralValue for Spectrum {
    fn at(&self, lambda: Nm) -> f64 {
        self.eval(lambda)
    }
}

impl SpectralValue for IndexedSpectrum {
    #[inline]
    fn at(&self, lambda: Nm) -> f64 {
        self.eval(lambda)
    }
}

/// A spectrum with its grid index. Evaluates exactly as the spectrum does.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexedSpectrum {
    spectrum: Spectrum,
    /// The table's first wavelength.
    lo: Nm,
    /// Grid cells per nm.
    cells_per_nm: f64,
    /// `start[c]`: the segment (index of its left sample) holding the start of cell c − 1.
    start: Vec<u32>,
}

impl IndexedSpectrum {
    /// Indexes `spectrum`.
    pub fn new(spectrum: Spectrum) -> IndexedSpectrum {
        let (lo, hi) = spectrum.range();
        let cells = spectrum.wavelengths().len();
        let cells_per_nm = cells as f64 / (hi - lo);
        let start = (0..cells).map(|c| spectrum.segment(lo + c.saturating_sub(1) as f64 / cells_per_nm) as u32).collect();
        IndexedSpectrum { spectrum, lo, cells_per_nm, start }
    }

    /// The value at `lambda`, equal to `Spectrum::eval(lambda)`.
    #[inline]
    pub fn eval(&self, lambda: Nm) -> f64 {
        // `as usize` saturates: wavelengths below the table (and NaN) give cell 0.
        let cell = (((lambda - self.lo) * self.cells_per_nm) as usize).min(self.start.len() - 1);
        let mut cursor = self.start[cell] as usize;
        self.spectrum.eval_sweep(lambda, &mut cursor)
    }

    /// The spectrum indexed.
    pub fn spectrum(&self) -> &Spectrum {
        &self.spectrum
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::spectrum::Outside;

    proptest! {
        /// Bit-identical to `Spectrum::eval` on irregular tables, at random wavelengths,
        /// at every sample, just beside every sample, and outside the table.
        #[test]
        fn evaluates_exactly_as_the_spectrum(
            steps in prop::collection::vec(1e-3f64..50.0, 1..60),
            values in prop::collection::vec(-1e3f64..1e3, 61),
            start in 200.0f64..500.0,
            hold in any::<bool>(),
            probes in prop::collection::vec(0.0f64..1.0, 50),
        ) {
            let mut w = vec![start];
            for s in &steps {
                w.push(w[w.len() - 1] + s);
            }
            let v = values[..w.len()].to_vec();
            let s = Spectrum::new(w.clone(), v, if hold { Outside::Hold } else { Outside::Zero }).unwrap();
            let indexed = IndexedSpectrum::new(s.clone());
            let (lo, hi) = s.range();
            let mut at: Vec<Nm> = probes.iter().map(|u| lo - 10.0 + u * (hi - lo + 20.0)).collect();
            for &x in &w {
                at.extend([x, x.next_up(), x.next_down()]);
            }
            for x in at {
                prop_assert_eq!(indexed.eval(x).to_bits(), s.eval(x).to_bits(), "at {} nm", x);
            }
        }
    }
}
