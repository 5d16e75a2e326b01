//! Frames the calibration cannot use: one so dark that its grey patches cannot be told
//! apart, or so over-exposed that its greys clip. In a bracket such a frame is dropped by
//! name (a warning, and a record in the calibration and its report) and the fit goes on
//! with the others, when enough remain; a frame that is dark or clipped for another reason
//! than its exposure (wrong corners) is still refused with what is wrong.

use serde::{Deserialize, Serialize};

use super::chart::{self, NEUTRALS, PatchSample};

/// A frame whose white patch is below this fraction of the largest code in every channel
/// is too dark: five codes of an 8-bit file, where the six greys span a few codes and
/// quantisation, not light, sets their order.
pub const DARK_CODE: f64 = 0.02;

/// A frame with this many of its six greys clipped in a channel is over-exposed: the
/// neutral row no longer falls from white to black, so neither its orientation nor the
/// response can be read from it.
pub const CLIPPED_GREYS: usize = 3;

/// Why a frame is not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unusable {
    /// Under-exposed: the white patch is below [`DARK_CODE`].
    TooDark,
    /// Over-exposed: [`CLIPPED_GREYS`] greys or more clip.
    Clipped,
}

/// A frame left out of the calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    /// Its position among the photographs given (0-based).
    pub index: usize,
    /// The file, as given.
    pub file: String,
    /// Why.
    pub why: Unusable,
    /// The numbers behind it, for the user.
    pub detail: String,
}

/// Why a frame with these patch code statistics (`max_code` the file's largest code) is
/// unusable, if it is: too dark (checked first: a dark frame clips nothing) or clipped.
/// A frame whose neutral row falls from white to black as the corners say is kept whatever
/// its exposure; its clipped and near-black patches are flagged one by one.
pub fn unusable(codes: &[PatchSample], max_code: f64) -> Option<(Unusable, String)> {
    let brightness: Vec<f64> = codes.iter().map(|s| s.mean.iter().sum()).collect();
    if matches!(chart::orientation(&brightness), Ok(chart::Orientation::AsGiven)) {
        return None;
    }
    let white = codes[NEUTRALS[0]].mean.iter().copied().fold(0.0, f64::max) / max_code;
    if white < DARK_CODE {
        return Some((Unusable::TooDark, format!("its white patch is at {:.2} % of the largest code (below {:.0} %)", 100.0 * white, 100.0 * DARK_CODE)));
    }
    let clipped = (0..3).map(|c| NEUTRALS.iter().filter(|&&p| codes[p].clipped[c]).count()).max().unwrap_or(0);
    (clipped >= CLIPPED_GREYS).then(|| (Unusable::Clipped, format!("{clipped} of its 6 grey patches clip")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart_codes(scale: f64, clip: f64) -> Vec<PatchSample> {
        let mut b: Vec<f64> = (0..24).map(|p| 0.2 + 0.4 * ((p * 7) % 11) as f64 / 11.0).collect();
        for (k, g) in [0.9, 0.59, 0.36, 0.2, 0.09, 0.03].iter().enumerate() {
            b[18 + k] = *g;
        }
        b.iter()
            .map(|&v| {
                let x = (v * scale).min(clip);
                PatchSample { mean: [x; 3], spread: [0.0; 3], pixels: 100, clipped: [x >= clip; 3] }
            })
            .collect()
    }

    #[test]
    fn dark_and_clipped_frames_are_told_from_good_ones() {
        assert_eq!(unusable(&chart_codes(1.0, 1.0), 1.0), None);
        // One grey clipped: the row still falls.
        assert_eq!(unusable(&chart_codes(1.2, 1.0), 1.0), None);
        let dark: Vec<PatchSample> = chart_codes(1.0, 1.0).into_iter().map(|s| PatchSample { mean: [0.004; 3], ..s }).collect();
        assert_eq!(unusable(&dark, 1.0).unwrap().0, Unusable::TooDark);
        let (why, detail) = unusable(&chart_codes(4.0, 1.0), 1.0).unwrap();
        assert_eq!((why, detail.as_str()), (Unusable::Clipped, "3 of its 6 grey patches clip"));
        // Neither dark nor clipped, but the row does not fall (wrong corners): not dropped
        // here, the orientation check says what is wrong.
        let mut swapped = chart_codes(1.0, 1.0);
        swapped.swap(19, 20);
        assert_eq!(unusable(&swapped, 1.0), None);
    }
}
