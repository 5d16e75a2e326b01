//! The fit of two swept parameters (a cartesian sweep): the metric over the grid of both,
//! its best cell and the region of cells the metric's noise cannot tell from it.
//!
//! # Method
//!
//! The best cell is the one of lowest metric value f* (the first in row order on a tie),
//! with noise σ*. A cell of value f and noise σ is in the uncertainty region when
//! f − f* ≤ √(σ² + σ*²): the two differ by less than one standard deviation of the
//! difference of two independent noisy values, so the noise cannot say which is better.
//! Each parameter's interval spans the region's values of it. With zero noise the region
//! is the best cell and the cells of equal value. Two parameters that trade off against
//! each other (a highlight's exponent and albedo) show as a region stretched along a
//! diagonal, which the two intervals alone would hide; the heat map
//! ([`crate::plot::HeatMap`]) shows it whole.

use serde::Serialize;

use super::{Interval, Spacing};

/// A metric over a grid of two parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricMap {
    /// The first parameter's values, ascending.
    pub xs: Vec<f64>,
    /// The second parameter's values, ascending.
    pub ys: Vec<f64>,
    /// The metric at (xs[i], ys[j]) as `values[i][j]` (lower is better); `None` where the
    /// sweep point has no value.
    pub values: Vec<Vec<Option<f64>>>,
    /// The metric's Monte Carlo noise (standard deviation) at each cell, 0 when not known.
    pub noise: Vec<Vec<f64>>,
}

/// The fit of a [`MetricMap`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapFit {
    /// Each parameter's spacing (for the axes of its plot).
    pub spacing: [Spacing; 2],
    /// The best cell's indices `[i, j]`.
    pub cell: [usize; 2],
    /// The best cell's parameter values.
    pub best: [f64; 2],
    /// The metric there.
    pub value: f64,
    /// The cells (`[i, j]`) within the noise of the best, the best among them.
    pub region: Vec<[usize; 2]>,
    /// Each parameter's range over the region.
    pub uncertainty: [Interval; 2],
}

impl MetricMap {
    /// A map from sweep points `(x, y, value, noise)`, any order; each (x, y) at most once.
    pub fn from_points(points: &[(f64, f64, f64, f64)]) -> anyhow::Result<MetricMap> {
        let axis = |pick: fn(&(f64, f64, f64, f64)) -> f64| {
            let mut v: Vec<f64> = points.iter().map(pick).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let (xs, ys) = (axis(|p| p.0), axis(|p| p.1));
        let mut values = vec![vec![None; ys.len()]; xs.len()];
        let mut noise = vec![vec![0.0; ys.len()]; xs.len()];
        for &(x, y, f, s) in points {
            anyhow::ensure!(
                x.is_finite() && y.is_finite() && f.is_finite() && s.is_finite() && s >= 0.0,
                "the sweep point ({x}, {y}) has metric {f} ± {s}: a fit needs finite values and a noise ≥ 0"
            );
            let (i, j) = (xs.partition_point(|&v| v < x), ys.partition_point(|&v| v < y));
            anyhow::ensure!(values[i][j].is_none(), "the parameters take the values ({x}, {y}) at two sweep points; a fit needs each pair once");
            values[i][j] = Some(f);
            noise[i][j] = s;
        }
        Ok(MetricMap { xs, ys, values, noise })
    }

    /// The values as `(i, j, value)`, in row order.
    fn cells(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.values.iter().enumerate().flat_map(|(i, row)| row.iter().enumerate().filter_map(move |(j, v)| v.map(|v| (i, j, v))))
    }
}

/// Fits `map` by the method of the module documentation.
pub fn fit(map: &MetricMap) -> anyhow::Result<MapFit> {
    let (bi, bj, value) = map
        .cells()
        .fold(None, |best: Option<(usize, usize, f64)>, c| if best.is_some_and(|b| b.2 <= c.2) { best } else { Some(c) })
        .ok_or_else(|| anyhow::anyhow!("no sweep point has a value of the metric to fit"))?;
    let sigma = map.noise[bi][bj];
    let region: Vec<[usize; 2]> = map.cells().filter(|&(i, j, v)| v - value <= map.noise[i][j].hypot(sigma)).map(|(i, j, _)| [i, j]).collect();
    let span = |values: &[f64], k: usize| {
        let of = region.iter().map(|c| values[c[k]]);
        Interval { low: of.clone().fold(f64::INFINITY, f64::min), high: of.fold(f64::NEG_INFINITY, f64::max) }
    };
    Ok(MapFit {
        spacing: [Spacing::of(&map.xs), Spacing::of(&map.ys)],
        cell: [bi, bj],
        best: [map.xs[bi], map.ys[bj]],
        value,
        uncertainty: [span(&map.xs, 0), span(&map.ys, 1)],
        region,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valley along a diagonal: f = (u − v)² + 0.1 (u + v − 4)², minimum at (2, 2), on a
    /// 5 × 5 grid of 0 … 4, missing one point.
    fn valley(noise: f64) -> Vec<(f64, f64, f64, f64)> {
        let mut points = Vec::new();
        for u in 0..5 {
            for v in 0..5 {
                let (u, v) = (f64::from(u), f64::from(v));
                if (u, v) != (0.0, 4.0) {
                    points.push((u, v, (u - v).powi(2) + 0.1 * (u + v - 4.0).powi(2), noise));
                }
            }
        }
        points
    }

    #[test]
    fn the_best_cell_and_the_region_within_noise_are_found() {
        let map = MetricMap::from_points(&valley(0.0)).unwrap();
        assert_eq!(map.values[0][4], None);
        let exact = fit(&map).unwrap();
        assert_eq!((exact.cell, exact.best, exact.value), ([2, 2], [2.0, 2.0], 0.0));
        assert_eq!(exact.region, [[2, 2]], "zero noise: only the best cell");
        assert_eq!(exact.uncertainty, [Interval { low: 2.0, high: 2.0 }; 2]);
        // σ = 0.3 everywhere: cells within √0.18 ≈ 0.42 of the minimum. Along the valley
        // (1, 1) and (3, 3) are at 0.4, across it (1, 2) is at 1.1.
        let wide = fit(&MetricMap::from_points(&valley(0.3)).unwrap()).unwrap();
        assert_eq!(wide.region, [[1, 1], [2, 2], [3, 3]], "along the valley, not across it");
        assert_eq!(wide.uncertainty, [Interval { low: 1.0, high: 3.0 }; 2]);
    }

    #[test]
    fn bad_points_are_refused() {
        assert!(fit(&MetricMap::from_points(&[]).unwrap()).unwrap_err().to_string().contains("no sweep point"));
        assert!(MetricMap::from_points(&[(1.0, 1.0, 0.0, 0.0), (1.0, 1.0, 1.0, 0.0)]).unwrap_err().to_string().contains("two sweep points"));
        assert!(MetricMap::from_points(&[(1.0, 1.0, f64::NAN, 0.0)]).unwrap_err().to_string().contains("finite"));
    }
}
