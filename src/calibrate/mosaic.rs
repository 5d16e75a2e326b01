//! Colour filter array mosaics: telling a raw Bayer mosaic from an RGB photograph, and
//! demosaicing one the manifest declares.
//!
//! A sensor behind a 2 × 2 Bayer filter records one colour per pixel. Saved as a grey image
//! the mosaic loads with R = G = B; saved in colour it has 2 × 2-periodic structure, each cell
//! holding four colours. Either way a calibration would fit three curves to what is not three
//! channels, so both are refused unless the photo's entry declares the pattern
//! (`mosaic: {pattern: GBRG}`). Detection compares pixel differences one and two pixels
//! apart: in a photograph the image varies more over two pixels than over one, in a mosaic
//! neighbours sit under different filters and differ far more than pixels two apart, which
//! share a filter.
//!
//! Demosaicing is bilinear: a missing colour is the mean of the pixels of the 3 × 3
//! neighbourhood that have it (the baseline of Malvar, He & Cutler, "High-quality linear
//! interpolation for demosaicing of Bayer-patterned color images", ICASSP 2004). It blurs
//! edges and makes colour fringes there, but inside a flat patch it is exact, and the
//! calibration samples only patch centres ([`super::chart::SAMPLED_FRACTION`]).

use serde::{Deserialize, Serialize};

use super::photo::Photo;

/// A 2 × 2 Bayer pattern, named by its colours left to right, top to bottom from the top left
/// pixel (the DNG `CFAPattern` order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[allow(clippy::upper_case_acronyms)]
pub enum Pattern {
    /// Red top left, blue bottom right.
    RGGB,
    /// Blue top left, red bottom right.
    BGGR,
    /// Green, red / blue, green.
    GRBG,
    /// Green, blue / red, green.
    GBRG,
}

impl Pattern {
    /// The colour (0 red, 1 green, 2 blue) of the filter over pixel (x, y).
    pub fn colour(self, x: usize, y: usize) -> usize {
        let cell: [usize; 4] = match self {
            Pattern::RGGB => [0, 1, 1, 2],
            Pattern::BGGR => [2, 1, 1, 0],
            Pattern::GRBG => [1, 0, 2, 1],
            Pattern::GBRG => [1, 2, 0, 1],
        };
        cell[(y % 2) * 2 + x % 2]
    }

    /// The pattern whose 2 × 2 cell has these colours (0 red, 1 green, 2 blue) in the DNG
    /// `CFAPattern` order, if it is a Bayer pattern.
    pub fn from_cell(cell: [u8; 4]) -> Option<Pattern> {
        [Pattern::RGGB, Pattern::BGGR, Pattern::GRBG, Pattern::GBRG].into_iter().find(|p| (0..4).all(|k| p.colour(k % 2, k / 2) == cell[k] as usize))
    }
}

/// Neighbour differences one pixel apart larger than this many times those two apart mean a
/// mosaic: in a photograph of flat patches both are the noise (equal) and edges only add to
/// the second; a Bayer mosaic of a coloured chart has ratios of 5 and more.
const MOSAIC_RATIO: f64 = 2.0;

/// Why `photo` looks like a mosaic, if it does (see the module docs).
pub fn looks_like_mosaic(photo: &Photo) -> Option<String> {
    if photo.pixels.iter().all(|p| p[0] == p[1] && p[1] == p[2]) {
        return Some("every pixel has R = G = B: this is a grey image, such as a raw Bayer mosaic saved as one channel".into());
    }
    let (w, h) = (photo.width, photo.height);
    let (mut near, mut far) = (0.0, 0.0);
    for y in 0..h.saturating_sub(2) {
        for x in 0..w.saturating_sub(2) {
            let at = |dx: usize, dy: usize| photo.get(x + dx, y + dy);
            let (p, diff) = (at(0, 0), |a: [f32; 3], b: [f32; 3]| (0..3).map(|c| (a[c] - b[c]).abs() as f64).sum::<f64>());
            near += diff(p, at(1, 0)) + diff(p, at(0, 1));
            far += diff(p, at(2, 0)) + diff(p, at(0, 2));
        }
    }
    (near > MOSAIC_RATIO * far).then(|| {
        format!(
            "neighbouring pixels differ {:.1}× more than pixels two apart: the image has the 2 × 2 structure of a Bayer mosaic",
            near / far.max(f64::MIN_POSITIVE)
        )
    })
}

/// The image as the calibration reads it: demosaiced when the manifest declares a mosaic
/// `declared` (which must be a one-channel image), refused when it looks like one and none
/// is declared.
pub fn prepare(photo: Photo, declared: Option<Pattern>) -> anyhow::Result<Photo> {
    match declared {
        Some(pattern) => {
            anyhow::ensure!(
                photo.pixels.iter().all(|p| p[0] == p[1] && p[1] == p[2]),
                "`mosaic: {{pattern: {pattern:?}}}` is declared but the image has three different channels: a mosaic is read from a one-channel (grey) image; \
                 remove `mosaic:` if the photo is already in colour"
            );
            let plane: Vec<f32> = photo.pixels.iter().map(|p| p[0]).collect();
            Ok(demosaic(&plane, photo.width, photo.height, photo.bits, pattern))
        }
        None => match looks_like_mosaic(&photo) {
            Some(why) => anyhow::bail!(
                "{why}; the calibration needs three colour channels. If it is a raw mosaic, declare its pattern in the photo's entry \
                 (`mosaic: {{pattern: RGGB}}`, or BGGR, GRBG, GBRG) to demosaic it; otherwise give the camera's colour image"
            ),
            None => Ok(photo),
        },
    }
}

/// Bilinear demosaicing of the one-channel `plane` (`width` × `height`, row-major) under
/// `pattern`: each pixel keeps its own colour and takes each other colour as the mean of its
/// 3 × 3 neighbours that have it (see the module docs).
pub fn demosaic(plane: &[f32], width: usize, height: usize, bits: u32, pattern: Pattern) -> Photo {
    let mut photo = Photo::new(width, height, bits);
    for y in 0..height {
        for x in 0..width {
            let mut sum = [0.0f64; 3];
            let mut count = [0u32; 3];
            for ny in y.saturating_sub(1)..(y + 2).min(height) {
                for nx in x.saturating_sub(1)..(x + 2).min(width) {
                    let c = pattern.colour(nx, ny);
                    sum[c] += plane[ny * width + nx] as f64;
                    count[c] += 1;
                }
            }
            let own = pattern.colour(x, y);
            photo.pixels[y * width + x] = std::array::from_fn(|c| if c == own { plane[y * width + x] } else { (sum[c] / count[c].max(1) as f64) as f32 });
        }
    }
    photo
}

/// The mosaic `pattern` would record of `photo`: each pixel's own colour, in all three
/// channels (a one-channel image as RGB). Synthetic raw photographs for the tests.
#[cfg(test)]
pub fn mosaiced(photo: &Photo, pattern: Pattern) -> Photo {
    let mut out = photo.clone();
    for y in 0..photo.height {
        for x in 0..photo.width {
            let v = photo.get(x, y)[pattern.colour(x, y)];
            out.pixels[y * photo.width + x] = [v; 3];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four flat colour blocks with a little deterministic texture, like a chart's patches.
    fn blocks() -> Photo {
        let mut p = Photo::new(40, 30, 16);
        for y in 0..30 {
            for x in 0..40 {
                let base = match (x < 20, y < 15) {
                    (true, true) => [0.6, 0.3, 0.1],
                    (false, true) => [0.1, 0.5, 0.2],
                    (true, false) => [0.2, 0.2, 0.7],
                    (false, false) => [0.4, 0.4, 0.4],
                };
                let t = 0.002 * (((x * 7 + y * 13) % 5) as f32 - 2.0);
                p.pixels[y * 40 + x] = base.map(|v| v + t);
            }
        }
        p
    }

    #[test]
    fn every_pattern_names_its_cell() {
        for p in [Pattern::RGGB, Pattern::BGGR, Pattern::GRBG, Pattern::GBRG] {
            let cell = [p.colour(0, 0), p.colour(1, 0), p.colour(0, 1), p.colour(1, 1)].map(|c| c as u8);
            assert_eq!(Pattern::from_cell(cell), Some(p));
            assert_eq!(cell.iter().filter(|&&c| c == 1).count(), 2, "{p:?}: two greens");
        }
        assert_eq!(Pattern::from_cell([0, 0, 1, 2]), None);
    }

    #[test]
    fn a_photo_is_not_a_mosaic_and_mosaics_are() {
        let photo = blocks();
        assert_eq!(looks_like_mosaic(&photo), None);
        let grey = mosaiced(&photo, Pattern::GBRG);
        assert!(looks_like_mosaic(&grey).unwrap().contains("R = G = B"));
        // A mosaic kept in colour: each pixel's value in its own channel only.
        let mut colour = photo.clone();
        for y in 0..30 {
            for x in 0..40 {
                let c = Pattern::RGGB.colour(x, y);
                colour.pixels[y * 40 + x] = std::array::from_fn(|k| if k == c { photo.get(x, y)[c] } else { 0.0 });
            }
        }
        assert!(looks_like_mosaic(&colour).unwrap().contains("2 × 2 structure"));
        assert!(prepare(grey, None).unwrap_err().to_string().contains("mosaic: {pattern: RGGB}"));
        assert!(prepare(photo, Some(Pattern::RGGB)).unwrap_err().to_string().contains("three different channels"));
    }

    #[test]
    fn bilinear_demosaicing_is_exact_inside_flat_areas() {
        let mut flat = blocks();
        for p in &mut flat.pixels {
            *p = [0.6, 0.3, 0.1];
        }
        for pattern in [Pattern::RGGB, Pattern::BGGR, Pattern::GRBG, Pattern::GBRG] {
            let back = prepare(mosaiced(&flat, pattern), Some(pattern)).unwrap();
            assert_eq!((back.width, back.height, back.bits), (40, 30, 16));
            for p in &back.pixels {
                for c in 0..3 {
                    assert!((p[c] - flat.pixels[0][c]).abs() < 1e-6, "{pattern:?}: {p:?}");
                }
            }
        }
        // Inside the blocks of the textured image, within the texture's amplitude.
        let photo = blocks();
        let back = demosaic(&mosaiced(&photo, Pattern::GRBG).pixels.iter().map(|p| p[0]).collect::<Vec<_>>(), 40, 30, 16, Pattern::GRBG);
        for (x, y) in [(5, 5), (30, 8), (8, 25), (33, 22)] {
            for c in 0..3 {
                assert!((back.get(x, y)[c] - photo.get(x, y)[c]).abs() <= 0.0081, "({x}, {y}) channel {c}");
            }
        }
    }
}
