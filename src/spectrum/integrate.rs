//! Exact integrals of products of piecewise-linear spectra.
//!
//! On the union of the factors' sample grids (plus their table ends, where a spectrum that is
//! zero outside jumps), every factor is linear, so a product of k factors is a polynomial of
//! degree k on each sub-interval. An n-point Gauss–Legendre rule is exact for degree 2n − 1,
//! so n = ⌊k/2⌋ + 1 points per sub-interval give the integral exactly (up to rounding): no
//! point sampling, no resampling to a common grid.

use super::{Nm, Spectrum};

/// Gauss–Legendre nodes and weights on [−1, 1] for n = 1..=4 (Abramowitz & Stegun 25.4.30).
const GAUSS_LEGENDRE: [&[(f64, f64)]; 4] = [
    &[(0.0, 2.0)],
    &[(-0.577_350_269_189_625_8, 1.0), (0.577_350_269_189_625_8, 1.0)],
    &[(-0.774_596_669_241_483_4, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.774_596_669_241_483_4, 5.0 / 9.0)],
    &[
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ],
];

/// The most factors [`integrate_product`] takes (degree 7 is what 4 Gauss points integrate).
pub const MAX_FACTORS: usize = 7;

/// The sorted breakpoints of `factors` strictly inside (lo, hi), with lo and hi at the ends.
fn union_grid(factors: &[&Spectrum], lo: Nm, hi: Nm) -> Vec<Nm> {
    let mut grid: Vec<Nm> = factors.iter().flat_map(|s| s.wavelengths().iter().copied()).filter(|&w| w > lo && w < hi).collect();
    grid.push(lo);
    grid.push(hi);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// ∫_lo^hi Π_i f_i(λ) dλ, exactly, each factor taken with its own rule outside its table.
/// The unit is the product of the factors' units times nm. Zero when hi ≤ lo; with no factor
/// it is hi − lo.
///
/// # Panics
/// With more than [`MAX_FACTORS`] factors (a programming error, not a data error).
pub fn integrate_product(factors: &[&Spectrum], lo: Nm, hi: Nm) -> f64 {
    assert!(factors.len() <= MAX_FACTORS, "integrate_product takes at most {MAX_FACTORS} factors");
    if hi <= lo || lo.is_nan() || hi.is_nan() {
        return 0.0;
    }
    let rule = GAUSS_LEGENDRE[factors.len() / 2];
    let grid = union_grid(factors, lo, hi);
    // Nodes increase through the sweep, so each factor keeps a cursor into its table.
    let mut cursors = [0usize; MAX_FACTORS];
    grid.windows(2)
        .map(|ab| {
            let (mid, half) = (0.5 * (ab[0] + ab[1]), 0.5 * (ab[1] - ab[0]));
            let mut sum = 0.0;
            for &(x, w) in rule {
                let l = mid + half * x;
                sum += w * factors.iter().zip(cursors.iter_mut()).map(|(s, c)| s.eval_sweep(l, c)).product::<f64>();
            }
            half * sum
        })
        .sum()
}

/// ∫_lo^hi f(λ) dλ, exactly.
pub fn integrate(s: &Spectrum, lo: Nm, hi: Nm) -> f64 {
    integrate_product(&[s], lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::Outside;
    use proptest::prelude::*;

    fn brute_force(factors: &[&Spectrum], lo: Nm, hi: Nm, step: Nm) -> f64 {
        // Midpoint sum on a fine grid.
        let n = ((hi - lo) / step).round() as usize;
        let h = (hi - lo) / n as f64;
        (0..n).map(|i| lo + (i as f64 + 0.5) * h).map(|w| factors.iter().map(|s| s.eval(w)).product::<f64>() * h).sum()
    }

    #[test]
    fn product_of_two_matches_a_brute_force_sum_at_0_01_nm() {
        let a = Spectrum::new(vec![380.0, 433.0, 512.5, 600.0, 780.0], vec![0.1, 0.9, 0.3, 0.7, 0.2], Outside::Hold).unwrap();
        let b = Spectrum::new(vec![400.0, 455.0, 470.0, 650.0, 700.0], vec![2.0, 0.0, 5.0, 1.0, 3.0], Outside::Zero).unwrap();
        let exact = integrate_product(&[&a, &b], 360.0, 830.0);
        let sum = brute_force(&[&a, &b], 360.0, 830.0, 0.01);
        assert!((exact - sum).abs() < 1e-6 * exact.abs(), "{exact} vs {sum}");
    }

    #[test]
    fn cubic_products_are_exact() {
        // x on [0, 1] three times: ∫ x³ = 1/4; with a zero rule the table end cuts it.
        let x = Spectrum::new(vec![1.0, 2.0], vec![0.0, 1.0], Outside::Zero).unwrap();
        assert!((integrate_product(&[&x, &x, &x], 0.0, 5.0) - 0.25).abs() < 1e-15);
        let held = x.clone().with_outside(Outside::Hold);
        assert!((integrate_product(&[&held, &held, &held], 0.0, 5.0) - 3.25).abs() < 1e-14);
        assert_eq!(integrate_product(&[], 2.0, 5.0), 3.0);
        assert_eq!(integrate(&x, 5.0, 2.0), 0.0);
    }

    fn spectrum_strategy() -> impl Strategy<Value = Spectrum> {
        prop::collection::vec((1.0f64..40.0, 0.0f64..2.0), 2..20).prop_map(|steps| {
            let mut w = 350.0;
            let (ws, vs): (Vec<_>, Vec<_>) = steps.into_iter().map(|(dw, v)| { w += dw; (w, v) }).unzip();
            Spectrum::new(ws, vs, Outside::Zero).unwrap()
        })
    }

    proptest! {
        #[test]
        fn splitting_the_range_preserves_the_integral(a in spectrum_strategy(), b in spectrum_strategy(), cut in 300.0f64..900.0) {
            let whole = integrate_product(&[&a, &b], 300.0, 900.0);
            let parts = integrate_product(&[&a, &b], 300.0, cut) + integrate_product(&[&a, &b], cut, 900.0);
            prop_assert!((whole - parts).abs() <= 1e-9 * (1.0 + whole.abs()));
        }

        #[test]
        fn resampling_on_a_finer_grid_preserves_integrals(a in spectrum_strategy(), b in spectrum_strategy()) {
            // Inserting a's values at b's wavelengths changes nothing: it is the same function.
            let mut grid: Vec<Nm> = a.wavelengths().iter().chain(b.wavelengths()).copied().filter(|&w| w >= a.range().0 && w <= a.range().1).collect();
            grid.sort_by(f64::total_cmp);
            grid.dedup();
            let fine = Spectrum::from_fn(grid, Outside::Zero, |w| a.eval(w)).unwrap();
            let (x, y) = (integrate_product(&[&a, &b], 300.0, 900.0), integrate_product(&[&fine, &b], 300.0, 900.0));
            prop_assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()));
        }
    }
}
