//! Corners that are not on the patch grid. A patch's sampled centre should be flat: its
//! pixels spread by the image noise only. The noise is measured in the same pixels from
//! neighbour differences (σ ≈ 1.4826 · median |Δ| / √2, which an edge through the area
//! hardly moves: it is a small fraction of the pairs), with the file's quantisation as a
//! floor (and a quarter percent of the patch's level, [`RELATIVE_FLOOR`]). Corners on the board's outer edge instead of the patch grid put frame and
//! neighbouring patches into the areas, and their spread rises far above the noise (37–46 %
//! instead of 0.6 % in issue 14). Then the corners are refined: the homography whose
//! patch areas have the least summed variance is searched by coordinate descent on the
//! eight corner coordinates, within half a cell of the given ones, and the calibration
//! goes on with a warning that gives the refined corners; if even they leave the patches
//! spread, the photo is refused with what is wrong.

use super::chart::{COLUMNS, ChartLocation, ROWS};
use super::photo::Photo;

/// A patch is spread when its standard deviation exceeds this many times the noise.
pub const SPREAD_FACTOR: f64 = 4.0;

/// The noise is taken as this fraction of a patch's level at least: a noiseless render lit
/// a little unevenly varies by less across a patch, and frame or a neighbouring patch in
/// the area makes it vary by ten times more.
pub const RELATIVE_FLOOR: f64 = 0.0025;

/// The corners are off when more than this many patches are spread: a patch or two can be
/// textured or dusty, a quarter of the chart cannot.
pub const MAX_SPREAD_PATCHES: usize = COLUMNS * ROWS / 4;

/// Fraction of a cell whose variance the search minimises: larger than the sampled centre
/// ([`super::chart::SAMPLED_FRACTION`]) so that the minimum is not a plateau as wide as a
/// patch's margin, smaller than a patch (84 % of a cell on a ColorChecker).
const SEARCH_FRACTION: f64 = 0.8;

/// How the corners were placed.
#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// The patch areas are as flat as the noise.
    AsGiven,
    /// The given corners left `spread` patches spread; these corners do not.
    Refined {
        /// The refined corners (pixels).
        corners: [[f64; 2]; 4],
        /// Patches spread at the given corners.
        spread: usize,
    },
}

/// The number of patches whose pixels (sampled centres, at `corners`) spread more than
/// [`SPREAD_FACTOR`] times the noise, and the largest ratio.
pub fn spread_patches(photo: &Photo, corners: [[f64; 2]; 4]) -> anyhow::Result<(usize, f64)> {
    let location = ChartLocation::new(corners, photo.width, photo.height)?;
    let floor = photo.max_code().map_or(0.0, |m| m as f64 / ((1u64 << photo.bits) - 1) as f64 / 12f64.sqrt());
    let noise = noise(photo, &location);
    let mut worst = 0.0f64;
    let mut count = 0;
    for (pixels, sigma) in location.pixels(photo, |v, _| v as f64)?.iter().zip(&noise) {
        let ratio = (0..3).map(|c| std_dev(pixels, c) / sigma[c].max(floor).max(RELATIVE_FLOOR * mean(pixels, c)).max(f64::MIN_POSITIVE)).fold(0.0, f64::max);
        worst = worst.max(ratio);
        count += usize::from(ratio > SPREAD_FACTOR);
    }
    Ok((count, worst))
}

fn mean(pixels: &[[f64; 3]], c: usize) -> f64 {
    pixels.iter().map(|p| p[c]).sum::<f64>() / pixels.len() as f64
}

fn std_dev(pixels: &[[f64; 3]], c: usize) -> f64 {
    let m = mean(pixels, c);
    (pixels.iter().map(|p| (p[c] - m).powi(2)).sum::<f64>() / (pixels.len() as f64 - 1.0).max(1.0)).sqrt()
}

/// The noise σ of each channel in each patch's sampled centre, from horizontal neighbour
/// differences (see the module docs).
fn noise(photo: &Photo, location: &ChartLocation) -> Vec<[f64; 3]> {
    let mut diffs = vec![[Vec::new(), Vec::new(), Vec::new()]; COLUMNS * ROWS];
    for y in 0..photo.height {
        let mut left = None;
        for x in 0..photo.width {
            let here = location.patch_at(x as f64 + 0.5, y as f64 + 0.5);
            if let Some(p) = here
                && left == here
            {
                for (c, d) in diffs[p].iter_mut().enumerate() {
                    d.push((photo.get(x, y)[c] - photo.get(x - 1, y)[c]).abs() as f64);
                }
            }
            left = here;
        }
    }
    diffs
        .into_iter()
        .map(|channels| {
            channels.map(|mut d| {
                if d.is_empty() {
                    return 0.0;
                }
                let mid = d.len() / 2;
                1.4826 * *d.select_nth_unstable_by(mid, f64::total_cmp).1 / 2f64.sqrt()
            })
        })
        .collect()
}

/// Checks the patch areas at `corners` against the noise; refines the corners when they are
/// off, or says why not.
pub fn place(photo: &Photo, corners: [[f64; 2]; 4]) -> anyhow::Result<Placement> {
    let (spread, worst) = spread_patches(photo, corners)?;
    if spread <= MAX_SPREAD_PATCHES {
        return Ok(Placement::AsGiven);
    }
    let refined = search(photo, corners)?;
    let (left, after) = spread_patches(photo, refined)?;
    anyhow::ensure!(
        left <= MAX_SPREAD_PATCHES,
        "{spread} of the 24 patches vary up to {worst:.0}× more than the image noise, and {left} still do (up to {after:.0}×) at the best corners within half a patch: \
         the corners are not on the chart's patch grid. Give the outer corners of the grid of patches (not of the board around it), in the order dark skin, \
         bluish green, black, white"
    );
    Ok(Placement::Refined { corners: refined, spread })
}

/// The corners within half a cell of `start` whose patch areas ([`SEARCH_FRACTION`] of each
/// cell) have the least summed variance: coordinate descent with steps from a quarter of
/// a cell down to a quarter of a pixel.
fn search(photo: &Photo, start: [[f64; 2]; 4]) -> anyhow::Result<[[f64; 2]; 4]> {
    let cell = ((start[1][0] - start[0][0]).hypot(start[1][1] - start[0][1]) / COLUMNS as f64)
        .min((start[3][0] - start[0][0]).hypot(start[3][1] - start[0][1]) / ROWS as f64);
    let within = |c: &[[f64; 2]; 4]| (0..4).all(|k| (c[k][0] - start[k][0]).hypot(c[k][1] - start[k][1]) <= 0.5 * cell);
    let mut best = start;
    let mut cost = variance(photo, best).unwrap_or(f64::INFINITY);
    let mut step = 0.25 * cell;
    while step >= 0.25 {
        let mut improved = true;
        while improved {
            improved = false;
            for k in 0..8 {
                for sign in [-1.0, 1.0] {
                    let mut trial = best;
                    trial[k / 2][k % 2] += sign * step;
                    if !within(&trial) {
                        continue;
                    }
                    if let Some(v) = variance(photo, trial)
                        && v < cost
                    {
                        (best, cost, improved) = (trial, v, true);
                    }
                }
            }
        }
        step *= 0.5;
    }
    Ok(best)
}

/// Σ over patches and channels of the variance of the pixels in the central
/// [`SEARCH_FRACTION`] of each cell at `corners`; `None` when the corners leave the image or
/// a cell holds fewer than two pixels.
fn variance(photo: &Photo, corners: [[f64; 2]; 4]) -> Option<f64> {
    let location = ChartLocation::new(corners, photo.width, photo.height).ok()?;
    let (xs, ys) = (corners.map(|c| c[0]), corners.map(|c| c[1]));
    let lo = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
    let hi = |v: [f64; 4], n: usize| (v.iter().copied().fold(0.0, f64::max).ceil() as usize).min(n);
    let mut sums = vec![[[0.0f64; 3]; 2]; COLUMNS * ROWS];
    let mut counts = vec![0usize; COLUMNS * ROWS];
    let margin = 0.5 * (1.0 - SEARCH_FRACTION);
    for y in lo(ys)..hi(ys, photo.height) {
        for x in lo(xs)..hi(xs, photo.width) {
            let [u, v] = location.homography().to_chart(x as f64 + 0.5, y as f64 + 0.5);
            let (cu, cv) = (u * COLUMNS as f64, v * ROWS as f64);
            let inside = |t: f64| (t.fract() - 0.5).abs() <= 0.5 - margin;
            if !(0.0..COLUMNS as f64).contains(&cu) || !(0.0..ROWS as f64).contains(&cv) || !inside(cu) || !inside(cv) {
                continue;
            }
            let p = cv as usize * COLUMNS + cu as usize;
            let px = photo.get(x, y);
            for c in 0..3 {
                sums[p][0][c] += px[c] as f64;
                sums[p][1][c] += (px[c] as f64).powi(2);
            }
            counts[p] += 1;
        }
    }
    if counts.iter().any(|&n| n < 2) {
        return None;
    }
    Some(sums.iter().zip(&counts).map(|(s, &n)| (0..3).map(|c| (s[1][c] - s[0][c].powi(2) / n as f64) / n as f64).sum::<f64>()).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::response::ResponseCurve;
    use crate::calibrate::synth::{self, Layout, Sensor};
    use crate::calibrate::testdata;
    use crate::spectrum::{ChartSet, Spectrum, cie};

    const CORNERS: [[f64; 2]; 4] = [[20.0, 25.0], [300.0, 15.0], [310.0, 205.0], [12.0, 195.0]];
    const SIZE: (usize, usize) = (360, 250);

    /// An 8-bit sRGB chart photograph at 0.5 % noise, the photos.
    fn photo() -> Photo {
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let lamp = cie::illuminant("D65").unwrap();
        let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        let t = synth::exposure_for(&cam, &lamp, &chart, 0.85).unwrap();
        let sensor = Sensor { shot_noise: 0.005, read_noise: 0.001, response: ResponseCurve::Srgb, seed: 5 };
        let p = synth::photograph(&cam, &lamp, &chart, t, &Layout { width: SIZE.0, height: SIZE.1, corners: CORNERS }, &sensor).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        p.write(&path, crate::calibrate::photo::Format::Png8).unwrap();
        Photo::read(&path).unwrap()
    }

    /// The image points of chart coordinates (`u0`, `v0`) … (`u1`, `v1`) of the chart at
    /// `CORNERS`, as corners.
    fn at_chart(u0: f64, v0: f64, u1: f64, v1: f64) -> [[f64; 2]; 4] {
        let loc = ChartLocation::new(CORNERS, SIZE.0, SIZE.1).unwrap();
        let h = loc.homography();
        [h.to_image(u0, v0), h.to_image(u1, v0), h.to_image(u1, v1), h.to_image(u0, v1)]
    }

    #[test]
    fn corners_on_the_grid_are_kept() {
        assert_eq!(place(&photo(), CORNERS).unwrap(), Placement::AsGiven);
    }

    #[test]
    fn corners_on_the_board_edge_are_refined_to_the_grid() {
        let photo = photo();
        // The outer edge of a board around the grid.
        let edge = at_chart(-0.04, -0.06, 1.04, 1.06);
        let (spread, worst) = spread_patches(&photo, edge).unwrap();
        assert!(spread > MAX_SPREAD_PATCHES && worst > 10.0, "{spread} patches spread, worst {worst}");
        let Placement::Refined { corners, spread: was } = place(&photo, edge).unwrap() else { panic!("not refined") };
        assert_eq!(was, spread);
        for (got, want) in corners.iter().zip(CORNERS) {
            assert!((got[0] - want[0]).hypot(got[1] - want[1]) < 3.0, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn corners_that_cannot_be_refined_are_refused_with_what_is_wrong() {
        // Half a cell off in both directions: every area straddles four patches, and the
        // grid is more than half a cell from every corner position that fits.
        let err = place(&photo(), at_chart(0.5 / 6.0, 0.5 / 4.0, 1.0 + 0.5 / 6.0, 1.0 + 0.5 / 4.0)).unwrap_err().to_string();
        assert!(err.contains("not on the chart's patch grid") && err.contains("not of the board"), "{err}");
    }
}
