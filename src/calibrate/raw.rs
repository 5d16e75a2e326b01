//! Camera raw files as the calibration reads them: DNG, and the makers' formats the
//! [rawler](https://crates.io/crates/rawler) crate decodes (CR2, CR3, NEF, ARW, ORF, RW2,
//! RAF, PEF, ...), made linear code values in [0, 1] without any of a raw developer's
//! colour processing.
//!
//! Per pixel of the active area (the sensor pixels that see light, DNG `ActiveArea`):
//!
//!   v = (raw − black) / (white − black)
//!
//! with `black` from the black-level repeat pattern (DNG 1.6 §`BlackLevel`: its origin is the
//! active area's top-left corner) and `white` the file's white level. Nothing is clipped at
//! zero, unlike a developer's output: noise around the black level must average to the
//! patch's true value, and a calibration that clipped it would bend the dark patches. Then
//! the Bayer mosaic is demosaiced ([`super::mosaic::demosaic`]); there is no white balance,
//! colour matrix, tone curve or orientation, so the three channels are the camera's own and
//! its response is linear (the manifest must say `response: {given: linear}`, and the
//! chart's corners are in the stored image's pixels, active area only). A `LinearRaw` DNG
//! (already three channels) only has its levels applied.
//!
//! Why rawler and not rawloader: both are LGPL-2.1 and both read DNG's black and white
//! levels, active area and CFA pattern, but rawloader 0.37.2 has no CR3 decoder and no
//! JPEG XL decoder (so no JPEG-XL-compressed DNG); rawler 0.8 has both and is maintained
//! with dnglab. Being LGPL, it is linked as a library the user can replace
//! (photomatch is built from source with cargo, so relinking against a changed rawler is a
//! rebuild); its licence is in `LICENSES/LGPL-2.1.txt`.

use std::path::Path;

use anyhow::Context as _;

use super::mosaic::{self, Pattern};
use super::photo::{MAX_PHOTO_BYTES, Photo};

/// File extensions read as camera raw files (compared without case).
pub const EXTENSIONS: &[&str] = &[
    "dng", "cr2", "cr3", "crw", "nef", "nrw", "arw", "srf", "sr2", "orf", "rw2", "raf", "pef", "srw", "3fr", "erf", "kdc", "dcr", "mef", "mos", "iiq",
];

/// Whether `path` names a camera raw file, by its extension.
pub fn is_raw(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// Reads the raw file at `path` as linear code values (see the module docs).
pub fn read(path: &Path) -> anyhow::Result<Photo> {
    let bytes = {
        use std::io::Read as _;
        let mut buf = Vec::new();
        crate::userfile::open(path, MAX_PHOTO_BYTES)?
            .read_to_end(&mut buf)
            .with_context(|| format!("reading {}", path.display()))?;
        buf
    };
    // rawler answers some malformed files with a panic (`todo!()` on unknown tag values);
    // a bad file must be an error naming it, not the end of the run.
    let decoded = std::panic::catch_unwind(|| {
        rawler::decode(
            &rawler::rawsource::RawSource::new_from_slice(&bytes),
            &rawler::decoders::RawDecodeParams::default(),
        )
    });
    let raw = match decoded {
        Ok(Ok(raw)) => raw,
        Ok(Err(e)) => anyhow::bail!(
            "{} is not a camera raw file rawler can read: {e}; convert it to a linear 16-bit TIFF (e.g. `dcraw -4 -T -o 0`)",
            path.display()
        ),
        Err(_) => anyhow::bail!(
            "{}: rawler failed on this file (it may be damaged or of an unsupported variant); convert it to a linear 16-bit TIFF (e.g. `dcraw -4 -T -o 0`)",
            path.display()
        ),
    };
    linear_photo(&raw).with_context(|| format!("reading {}", path.display()))
}

/// The active area of `raw` as linear, demosaiced code values.
fn linear_photo(raw: &rawler::RawImage) -> anyhow::Result<Photo> {
    let (full_w, full_h, cpp) = (raw.width, raw.height, raw.cpp);
    anyhow::ensure!(
        cpp == 1 || cpp == 3,
        "{cpp} samples per pixel: only Bayer mosaics (1) and linear RGB (3) are read"
    );
    let (left, top, width, height) = match raw.active_area {
        Some(a) => (a.p.x, a.p.y, a.d.w, a.d.h),
        None => (0, 0, full_w, full_h),
    };
    anyhow::ensure!(
        width > 0 && height > 0 && left + width <= full_w && top + height <= full_h,
        "the active area {width}×{height} at ({left}, {top}) is not inside the {full_w}×{full_h} image"
    );
    let data = raw.data.as_f32();
    anyhow::ensure!(
        data.len() == full_w * full_h * cpp,
        "the image data holds {} samples, not {full_w}×{full_h}×{cpp}",
        data.len()
    );
    let black = &raw.blacklevel;
    let black_levels = black.as_vec();
    anyhow::ensure!(
        black.width > 0 && black.height > 0 && black_levels.len() == black.width * black.height * black.cpp,
        "the black-level pattern is malformed"
    );
    let white = raw.whitelevel.as_vec();
    let white_of = |c: usize| white.get(c).or(white.first()).copied().unwrap_or(0.0);
    let black_of = |x: usize, y: usize, c: usize| black_levels[((y % black.height) * black.width + x % black.width) * black.cpp + c.min(black.cpp - 1)];
    // Once per cell of the black-level pattern, not per pixel.
    for (y, x, c) in (0..black.height).flat_map(|y| (0..black.width).flat_map(move |x| (0..cpp).map(move |c| (y, x, c)))) {
        let (b, w) = (black_of(x, y, c), white_of(c));
        anyhow::ensure!(w > b, "white level {w} is not above black level {b}");
    }
    // Active-area pixel (x, y), sample c: v = (raw − black) / (white − black).
    let level = |x: usize, y: usize, c: usize| -> f32 {
        let (b, w) = (black_of(x, y, c), white_of(c));
        let v = data[((top + y) * full_w + left + x) * cpp + c];
        (v - b) / (w - b)
    };
    let bits = u32::try_from(raw.bps).unwrap_or(16).clamp(1, 16);
    if cpp == 3 {
        let pixels = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| std::array::from_fn(|c| level(x, y, c))).collect();
        return Ok(Photo { width, height, pixels, bits });
    }
    let pattern = bayer_pattern(&raw.camera.cfa, left, top)?;
    let plane: Vec<f32> = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| level(x, y, 0)).collect();
    Ok(mosaic::demosaic(&plane, width, height, bits, pattern))
}

/// The Bayer pattern of the active area whose top-left pixel is (`left`, `top`) of the
/// full image, under rawler's `cfa` (whose origin is the full image's top-left).
fn bayer_pattern(cfa: &rawler::CFA, left: usize, top: usize) -> anyhow::Result<Pattern> {
    anyhow::ensure!(
        cfa.width == 2 && cfa.height == 2,
        "the colour filter array is {}×{}, not a 2×2 Bayer pattern (X-Trans and others are not read)",
        cfa.width,
        cfa.height
    );
    let cell: [u8; 4] = std::array::from_fn(|k| cfa.color_at(top + k / 2, left + k % 2) as u8);
    Pattern::from_cell(cell).with_context(|| format!("the colour filter array {cell:?} (0 red, 1 green, 2 blue) is not a Bayer pattern of red, green and blue"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::calibration::{Illumination, PhotoInput, ResponseMode, Settings, calibrate};
    use crate::calibrate::grid::Grid;
    use crate::calibrate::response::ResponseCurve;
    use crate::calibrate::sensitivity_fit::Smoothness;
    use crate::calibrate::synth::{self, Layout, Sensor};
    use crate::calibrate::{basis::BasisKind, testdata};
    use crate::spectrum::{ChartSet, Spectrum, cie};
    use tiff::tags::Tag;

    /// A Bayer DNG as a camera writes one: the raw IFD (the first and only one here), its
    /// CFA pattern relative to the active area, a 2 × 2 black-level pattern and a white level.
    struct Dng {
        width: u32,
        height: u32,
        /// Top, left, bottom, right (DNG `ActiveArea` order).
        active: [u32; 4],
        /// The active area's top-left 2 × 2 cell (0 red, 1 green, 2 blue).
        cfa: [u8; 4],
        black: [u16; 4],
        white: u16,
        /// Row-major raw values of the full image.
        data: Vec<u16>,
    }

    impl Dng {
        /// `photo` (linear, [0, 1]) recorded under `pattern` inside a border of masked
        /// pixels `top` rows and `left` columns wide (and 2 on the other sides).
        fn of(photo: &Photo, pattern: Pattern, top: u32, left: u32, black: [u16; 4], white: u16) -> Dng {
            let (w, h) = (photo.width as u32 + left + 2, photo.height as u32 + top + 2);
            let mut data = vec![0u16; (w * h) as usize];
            for y in 0..h {
                for x in 0..w {
                    let (ax, ay) = (x.wrapping_sub(left) as usize, y.wrapping_sub(top) as usize);
                    let b = black[(ay % 2) * 2 + ax % 2];
                    let v = if ax < photo.width && ay < photo.height {
                        photo.get(ax, ay)[pattern.colour(ax, ay)]
                    } else {
                        0.0
                    };
                    data[(y * w + x) as usize] = (f64::from(b) + f64::from(v) * f64::from(white - b)).round().clamp(0.0, 65535.0) as u16;
                }
            }
            let cfa = std::array::from_fn(|k| pattern.colour(k % 2, k / 2) as u8);
            Dng {
                width: w,
                height: h,
                active: [top, left, top + photo.height as u32, left + photo.width as u32],
                cfa,
                black,
                white,
                data,
            }
        }

        fn write(&self, path: &Path) {
            let mut file = std::fs::File::create(path).unwrap();
            let mut tiff = tiff::encoder::TiffEncoder::new(&mut file).unwrap();
            let mut image = tiff.new_image::<tiff::encoder::colortype::Gray16>(self.width, self.height).unwrap();
            let e = image.encoder();
            let tag = Tag::from_u16_exhaustive;
            e.write_tag(tag(254), 0u32).unwrap(); // NewSubFileType: the main image
            e.write_tag(tag(262), 32803u16).unwrap(); // PhotometricInterpretation: CFA
            e.write_tag(tag(271), "photomatch").unwrap(); // Make
            e.write_tag(tag(272), "test sensor").unwrap(); // Model
            e.write_tag(tag(33421), &[2u16, 2][..]).unwrap(); // CFARepeatPatternDim
            e.write_tag(tag(33422), &self.cfa[..]).unwrap(); // CFAPattern
            e.write_tag(tag(50706), &[1u8, 4, 0, 0][..]).unwrap(); // DNGVersion
            e.write_tag(tag(50708), "photomatch test sensor").unwrap(); // UniqueCameraModel
            e.write_tag(tag(50713), &[2u16, 2][..]).unwrap(); // BlackLevelRepeatDim
            e.write_tag(tag(50714), &self.black[..]).unwrap(); // BlackLevel
            e.write_tag(tag(50717), self.white).unwrap(); // WhiteLevel
            e.write_tag(tag(50829), &self.active[..]).unwrap(); // ActiveArea
            image.write_data(&self.data).unwrap();
        }
    }

    /// A flat photo with one colour per quadrant.
    fn quadrants(w: usize, h: usize) -> Photo {
        let mut p = Photo::new(w, h, 16);
        for y in 0..h {
            for x in 0..w {
                p.pixels[y * w + x] = match (x < w / 2, y < h / 2) {
                    (true, true) => [0.8, 0.4, 0.1],
                    (false, true) => [0.05, 0.6, 0.3],
                    (true, false) => [0.2, 0.2, 0.9],
                    (false, false) => [0.5, 0.5, 0.5],
                };
            }
        }
        p
    }

    #[test]
    fn levels_active_area_and_every_bayer_phase_come_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let truth = quadrants(40, 30);
        let black = [512, 514, 510, 516];
        let white = 16383;
        for pattern in [Pattern::RGGB, Pattern::BGGR, Pattern::GRBG, Pattern::GBRG] {
            // An odd left border puts another phase of the pattern at the full image's origin.
            let path = dir.path().join(format!("{pattern:?}.dng"));
            Dng::of(&truth, pattern, 2, 3, black, white).write(&path);
            assert!(is_raw(&path));
            let photo = Photo::read(&path).unwrap();
            assert_eq!(
                (photo.width, photo.height, photo.bits),
                (40, 30, 16),
                "{pattern:?}: only the active area is read"
            );
            let step = 0.5 / f32::from(white - 516);
            for y in 0..30 {
                for x in 0..40 {
                    let own = pattern.colour(x, y);
                    let (got, want) = (photo.get(x, y)[own], truth.get(x, y)[own]);
                    assert!((got - want).abs() <= step * 1.01, "{pattern:?} ({x}, {y}) channel {own}: {got} vs {want}");
                }
            }
            // Inside a flat quadrant (away from its edges) demosaicing is exact.
            for c in 0..3 {
                assert!(
                    (photo.get(10, 8)[c] - truth.get(10, 8)[c]).abs() <= step * 1.01,
                    "{pattern:?} interpolated channel {c}"
                );
            }
        }
    }

    #[test]
    fn noise_below_the_black_level_stays_negative_so_dark_means_are_unbiased() {
        let dir = tempfile::tempdir().unwrap();
        let mut dng = Dng::of(&Photo::new(8, 8, 16), Pattern::RGGB, 2, 2, [100; 4], 4095);
        // Row 2 is the active area's first row: raw 90 is 10 codes below black.
        dng.data[(2 * dng.width + 2) as usize] = 90;
        let path = dir.path().join("dark.dng");
        dng.write(&path);
        let v = Photo::read(&path).unwrap().get(0, 0)[0];
        assert!((v - -10.0 / 3995.0).abs() < 1e-7, "{v}");
    }

    #[test]
    fn damaged_and_foreign_files_are_errors_that_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.dng");
        Dng::of(&quadrants(16, 16), Pattern::RGGB, 2, 2, [64; 4], 1023).write(&good);
        let bytes = std::fs::read(&good).unwrap();
        let cut = dir.path().join("cut.dng");
        std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
        let text = dir.path().join("notes.nef");
        std::fs::write(&text, "not a raw file").unwrap();
        for path in [cut, text] {
            let e = format!("{:#}", Photo::read(&path).unwrap_err());
            assert!(e.contains(&path.display().to_string()) && e.contains("TIFF"), "{e}");
        }
        // A filter of two colours (rawler refuses it) or of four (red, green, blue and
        // emerald: rawler reads it) is not a Bayer pattern of red, green and blue.
        for (name, cfa, why) in [("two_colours.dng", [0, 1, 1, 0], "rawler"), ("rgbe.dng", [0, 1, 3, 2], "not a Bayer pattern")] {
            let mut dng = Dng::of(&quadrants(16, 16), Pattern::RGGB, 2, 2, [64; 4], 1023);
            dng.cfa = cfa;
            let path = dir.path().join(name);
            dng.write(&path);
            let e = format!("{:#}", Photo::read(&path).unwrap_err());
            assert!(e.contains(name) && e.contains(why), "{e}");
        }
    }

    /// A chart photographed linearly, written as a 14-bit DNG with a black-level pattern and
    /// an odd active-area offset, calibrates like the same photo as a linear EXR.
    #[test]
    fn a_dng_chart_calibrates_with_a_linear_response() {
        let dir = tempfile::tempdir().unwrap();
        let camera = testdata::camera("rawtoaces_nikon_d5100.csv");
        let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        let corners = [[20.0, 25.0], [300.0, 15.0], [310.0, 205.0], [12.0, 195.0]];
        let linear = ResponseCurve::Linear { black: 0.0, saturation: 1.0 };
        let mut inputs = Vec::new();
        for lamp_name in ["A", "D65"] {
            let lamp = cie::illuminant(lamp_name).unwrap();
            let t = synth::exposure_for(&camera, &lamp, &chart, 0.85).unwrap();
            let sensor = Sensor {
                shot_noise: 0.01,
                read_noise: 0.002,
                response: linear.clone(),
                seed: 5,
            };
            let photo = synth::photograph(
                &camera,
                &lamp,
                &chart,
                t,
                &Layout {
                    width: 320,
                    height: 220,
                    corners,
                },
                &sensor,
            )
            .unwrap();
            let path = dir.path().join(format!("{lamp_name}.dng"));
            Dng::of(&photo, Pattern::GRBG, 4, 3, [600, 602, 598, 604], 16383).write(&path);
            inputs.push(PhotoInput {
                path,
                lamp,
                exposure: t,
                corners,
                mosaic: None,
                flat_field: None,
            });
        }
        let settings = Settings {
            grid: Grid::new(400.0, 720.0, 10.0).unwrap(),
            basis: BasisKind::Gaussian { n: 8 },
            smoothness: Smoothness::None,
            response: ResponseMode::Given(linear),
            reflectances: chart.clone(),
            training: Vec::new(),
            candidates: Vec::new(),
            illumination: Illumination::Even,
        };
        let cal = calibrate(&inputs, &settings).unwrap();
        let d65 = cie::illuminant("D65").unwrap();
        let want = synth::signals(&camera, &d65, &chart, 1.0);
        let got = synth::signals(&cal.sensitivities, &d65, &chart, 1.0);
        let k = want.iter().flatten().zip(got.iter().flatten()).map(|(w, g)| w * g).sum::<f64>() / got.iter().flatten().map(|g| g * g).sum::<f64>();
        let err = want
            .iter()
            .zip(&got)
            .map(|(w, g)| (0..3).map(|c| (w[c] - k * g[c]).powi(2)).sum::<f64>().sqrt() / w.iter().map(|v| v * v).sum::<f64>().sqrt())
            .sum::<f64>()
            / 24.0;
        assert!(err < 0.02, "mean relative RGB error under D65 {err}");
    }
}
