//! The ColorChecker Classic in a photograph: its 6 × 4 layout, locating the patches through
//! the homography of the four outer corners, robust sampling of each patch, and the
//! orientation check from the neutral row.
//!
//! Corners are the outer corners of the patch grid, in the order: by dark skin (patch 1),
//! by bluish green (patch 6), by black (patch 24), by white (patch 19). Patches are
//! numbered left to right, top to bottom as the chart is read, so white … black is the last
//! row.

use super::homography::Homography;
use super::photo::Photo;

/// Columns of the chart.
pub const COLUMNS: usize = 6;
/// Rows of the chart.
pub const ROWS: usize = 4;
/// Number of patches.
pub const PATCHES: usize = COLUMNS * ROWS;
/// Indices of the neutral patches, white to black.
pub const NEUTRALS: [usize; 6] = [18, 19, 20, 21, 22, 23];

/// The fraction of a patch cell's width and height that is sampled, around its centre.
pub const SAMPLED_FRACTION: f64 = 0.6;
/// The fewest pixels a patch's sampled area must hold.
pub const MIN_PIXELS: usize = 16;
/// Fraction of pixels trimmed from each end before averaging.
pub const TRIM: f64 = 0.1;

/// Where the chart is in the image.
#[derive(Clone, Debug)]
pub struct ChartLocation {
    homography: Homography,
}

/// One patch's statistics in one photograph.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PatchSample {
    /// Trimmed mean (10% each end) of each channel.
    pub mean: [f64; 3],
    /// Standard deviation of the pixels kept by the trim.
    pub spread: [f64; 3],
    /// Pixels in the sampled area.
    pub pixels: usize,
    /// More than 0.5% of the pixels reach the clipping level in this channel.
    pub clipped: [bool; 3],
}

impl ChartLocation {
    /// Locates the chart from its four outer corners (pixels, see the module docs), checking
    /// that they lie inside the `width` × `height` image.
    pub fn new(corners: [[f64; 2]; 4], width: usize, height: usize) -> anyhow::Result<ChartLocation> {
        const NAMES: [&str; 4] = ["dark skin", "bluish green", "black", "white"];
        for (c, name) in corners.iter().zip(NAMES) {
            anyhow::ensure!(
                c.iter().all(|v| v.is_finite()) && c[0] >= 0.0 && c[1] >= 0.0 && c[0] <= width as f64 && c[1] <= height as f64,
                "chart corner by {name} at ({}, {}) is outside the {width} × {height} image: corners are pixel coordinates (x right, y down)",
                c[0],
                c[1]
            );
        }
        Ok(ChartLocation { homography: Homography::from_unit_square(corners)? })
    }

    /// The chart-to-image homography.
    pub fn homography(&self) -> &Homography {
        &self.homography
    }

    /// Which patch chart point (u, v) is in, if it is in the sampled centre of one.
    pub fn patch_at(&self, x: f64, y: f64) -> Option<usize> {
        let [u, v] = self.homography.to_chart(x, y);
        let (cu, cv) = (u * COLUMNS as f64, v * ROWS as f64);
        if !(0.0..COLUMNS as f64).contains(&cu) || !(0.0..ROWS as f64).contains(&cv) {
            return None;
        }
        let margin = 0.5 * (1.0 - SAMPLED_FRACTION);
        let inside = |t: f64| (t.fract() - 0.5).abs() <= 0.5 - margin;
        (inside(cu) && inside(cv)).then(|| cv as usize * COLUMNS + cu as usize)
    }

    /// The pixels of each patch's sampled centre, as `map`ped code values (use it to
    /// linearise before averaging). Errors when a patch has fewer than [`MIN_PIXELS`].
    pub fn pixels(&self, photo: &Photo, map: impl Fn(f32, usize) -> f64) -> anyhow::Result<Vec<Vec<[f64; 3]>>> {
        let mut out = vec![Vec::new(); PATCHES];
        self.each_sampled(photo, |p, x, y| {
            let px = photo.get(x, y);
            out[p].push(std::array::from_fn(|c| map(px[c], c)));
        });
        if let Some((p, v)) = out.iter().enumerate().min_by_key(|(_, v)| v.len())
            && v.len() < MIN_PIXELS
        {
            anyhow::bail!(
                "the chart is too small to sample: patch {} has {} pixels in its central {:.0}% (need {MIN_PIXELS}); \
                 photograph it larger or check the corners",
                p + 1,
                v.len(),
                100.0 * SAMPLED_FRACTION
            );
        }
        Ok(out)
    }
}

impl ChartLocation {
    /// The chart coordinates (u, v) of the pixels [`ChartLocation::pixels`] gives, in the
    /// same order.
    pub fn positions(&self, photo: &Photo) -> Vec<Vec<[f64; 2]>> {
        let mut out = vec![Vec::new(); PATCHES];
        self.each_sampled(photo, |p, x, y| out[p].push(self.homography.to_chart(x as f64 + 0.5, y as f64 + 0.5)));
        out
    }

    /// Calls `f(patch, x, y)` for every pixel in a patch's sampled centre, row by row.
    fn each_sampled(&self, photo: &Photo, mut f: impl FnMut(usize, usize, usize)) {
        for y in 0..photo.height {
            for x in 0..photo.width {
                if let Some(p) = self.patch_at(x as f64 + 0.5, y as f64 + 0.5) {
                    f(p, x, y);
                }
            }
        }
    }
}

/// Robust statistics of one patch's pixels; a channel is clipped when more than 0.5% of the
/// pixels reach `clip` (in the same units as the pixels).
pub fn summarise(pixels: &[[f64; 3]], clip: f64) -> PatchSample {
    let mut mean = [0.0; 3];
    let mut spread = [0.0; 3];
    let mut clipped = [false; 3];
    for c in 0..3 {
        let mut v: Vec<f64> = pixels.iter().map(|p| p[c]).collect();
        v.sort_by(f64::total_cmp);
        let at_clip = v.iter().filter(|&&x| x >= clip).count();
        clipped[c] = at_clip as f64 > 0.005 * v.len() as f64;
        let cut = (TRIM * v.len() as f64).floor() as usize;
        let kept = &v[cut..v.len() - cut];
        let m = kept.iter().sum::<f64>() / kept.len() as f64;
        mean[c] = m;
        spread[c] = (kept.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (kept.len().max(2) - 1) as f64).sqrt();
    }
    PatchSample { mean, spread, pixels: pixels.len(), clipped }
}

/// How the chart's neutral row looks, if not where the corners put it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// As given.
    AsGiven,
    /// Rotated by 180°: the corners are listed starting from the wrong one.
    Rotated180,
    /// Mirrored left to right.
    MirroredHorizontally,
    /// Mirrored top to bottom.
    MirroredVertically,
}

/// Checks the orientation from the patch brightnesses (sum of channels, any monotone
/// scale): the neutral row must fall strictly from white to black, by a factor above 4.
/// Returns the orientation in which it does, or an error when no edge row looks neutral.
pub fn orientation(brightness: &[f64]) -> anyhow::Result<Orientation> {
    assert_eq!(brightness.len(), PATCHES);
    let row = |r: usize, reversed: bool| -> Vec<f64> {
        let mut v: Vec<f64> = (0..COLUMNS).map(|c| brightness[r * COLUMNS + c]).collect();
        if reversed {
            v.reverse();
        }
        v
    };
    let falls = |v: &[f64]| v.windows(2).all(|w| w[0] > w[1]) && v[0] > 4.0 * v[COLUMNS - 1].max(0.0);
    let candidates = [
        (Orientation::AsGiven, row(ROWS - 1, false)),
        (Orientation::Rotated180, row(0, true)),
        (Orientation::MirroredHorizontally, row(ROWS - 1, true)),
        (Orientation::MirroredVertically, row(0, false)),
    ];
    candidates
        .into_iter()
        .find(|(_, v)| falls(v))
        .map(|(o, _)| o)
        .ok_or_else(|| anyhow::anyhow!("no edge row of the chart falls from white to black: check that the corners are on the chart's patch grid"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 300 × 200 image of a chart whose patch p has code value (p + 1)/30 in red and
    /// decreasing neutral-row brightness, drawn with the same geometry.
    fn drawn(corners: [[f64; 2]; 4]) -> (Photo, ChartLocation) {
        let loc = ChartLocation::new(corners, 300, 200).unwrap();
        let mut photo = Photo::new(300, 200, 16);
        for y in 0..200 {
            for x in 0..300 {
                let [u, v] = loc.homography().to_chart(x as f64 + 0.5, y as f64 + 0.5);
                if (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v) {
                    let p = (v * 4.0) as usize * 6 + (u * 6.0) as usize;
                    photo.pixels[y * 300 + x] = [(p + 1) as f32 / 30.0, 0.5, 0.5];
                }
            }
        }
        (photo, loc)
    }

    #[test]
    fn patches_are_found_under_perspective() {
        let (photo, loc) = drawn([[20.0, 30.0], [280.0, 15.0], [270.0, 190.0], [35.0, 170.0]]);
        let px = loc.pixels(&photo, |v, _| v as f64).unwrap();
        for (p, pixels) in px.iter().enumerate() {
            let s = summarise(pixels, 1.0);
            assert!((s.mean[0] - (p + 1) as f64 / 30.0).abs() < 1e-6, "patch {p}: {:?}", s.mean);
            assert!(s.spread[0] < 1e-6 && s.pixels >= MIN_PIXELS && !s.clipped[0]);
        }
    }

    #[test]
    fn robust_mean_ignores_outliers_and_flags_clipping() {
        let mut pixels = vec![[0.5, 0.2, 1.0]; 300];
        pixels[3] = [50.0, 0.2, 1.0]; // one hot pixel: 0.3%, below the clipping threshold
        let s = summarise(&pixels, 1.0);
        assert!((s.mean[0] - 0.5).abs() < 1e-12);
        assert_eq!(s.clipped, [false, false, true]);
    }

    #[test]
    fn corners_outside_and_tiny_charts_are_clear_errors() {
        let err = ChartLocation::new([[0.0, 0.0], [310.0, 0.0], [300.0, 200.0], [0.0, 200.0]], 300, 200).unwrap_err().to_string();
        assert!(err.contains("bluish green") && err.contains("outside the 300 × 200 image"), "{err}");
        let (photo, _) = drawn([[20.0, 30.0], [280.0, 15.0], [270.0, 190.0], [35.0, 170.0]]);
        let tiny = ChartLocation::new([[10.0, 10.0], [22.0, 10.0], [22.0, 18.0], [10.0, 18.0]], 300, 200).unwrap();
        let err = tiny.pixels(&photo, |v, _| v as f64).unwrap_err().to_string();
        assert!(err.contains("too small to sample"), "{err}");
    }

    #[test]
    fn orientation_is_detected_from_the_neutral_row() {
        // Brightness of a real chart layout: colours around 0.2–0.6, greys 0.9 → 0.03.
        let mut b: Vec<f64> = (0..24).map(|p| 0.2 + 0.4 * ((p * 7) % 11) as f64 / 11.0).collect();
        for (k, g) in [0.9, 0.59, 0.36, 0.2, 0.09, 0.03].iter().enumerate() {
            b[18 + k] = *g;
        }
        assert_eq!(orientation(&b).unwrap(), Orientation::AsGiven);
        let rotated: Vec<f64> = b.iter().rev().copied().collect();
        assert_eq!(orientation(&rotated).unwrap(), Orientation::Rotated180);
        let mirrored: Vec<f64> = (0..24).map(|p| b[(p / 6) * 6 + 5 - p % 6]).collect();
        assert_eq!(orientation(&mirrored).unwrap(), Orientation::MirroredHorizontally);
        assert!(orientation(&[0.5; 24]).is_err());
    }
}
