//! Photographs as the calibration reads them: PNG and TIFF (8 or 16 bit), JPEG, linear
//! OpenEXR, and camera raw files (DNG, CR2, NEF, ...: [`super::raw`]), all as RGB code values.

use std::io::BufReader;
use std::path::Path;

use anyhow::Context as _;

/// Largest photograph file read: a 16-bit RGB TIFF of 60 megapixels is 360 MB and a float
/// EXR of it twice that, so a bigger file is not a photograph the calibration can use.
pub const MAX_PHOTO_BYTES: u64 = 1 << 30;

/// An RGB image of code values: integer formats are scaled so the largest code is 1; EXR
/// values are stored as they are (linear, unbounded).
#[derive(Clone, Debug, PartialEq)]
pub struct Photo {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major pixels, top row first.
    pub pixels: Vec<[f32; 3]>,
    /// Bits per channel of the file (8, 16, or 32 for floating-point EXR).
    pub bits: u32,
}

/// File formats the calibration writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// 8-bit PNG.
    Png8,
    /// 16-bit PNG.
    Png16,
    /// 16-bit TIFF.
    Tiff16,
    /// 32-bit float OpenEXR (linear).
    Exr,
}

impl Format {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png8 | Format::Png16 => "png",
            Format::Tiff16 => "tiff",
            Format::Exr => "exr",
        }
    }

    /// Number of code levels (0 for float).
    pub fn levels(self) -> u32 {
        match self {
            Format::Png8 => 256,
            Format::Png16 | Format::Tiff16 => 65536,
            Format::Exr => 0,
        }
    }
}

impl Photo {
    /// A black image.
    pub fn new(width: usize, height: usize, bits: u32) -> Photo {
        Photo { width, height, pixels: vec![[0.0; 3]; width * height], bits }
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }

    /// The largest code value of the file's format (1 for integer formats); `None` for
    /// float EXR, whose clipping level only the response curve knows.
    pub fn max_code(&self) -> Option<f32> {
        (self.bits <= 16).then_some(1.0)
    }

    /// Reads `path`: OpenEXR by its `.exr` extension, camera raw files by theirs
    /// ([`super::raw::EXTENSIONS`]), anything else by its content.
    pub fn read(path: &Path) -> anyhow::Result<Photo> {
        let is_exr = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let photo = if is_exr {
            read_exr(path)?
        } else if super::raw::is_raw(path) {
            super::raw::read(path)?
        } else {
            read_raster(path)?
        };
        anyhow::ensure!(photo.width > 0 && photo.height > 0, "{}: the image is empty", path.display());
        anyhow::ensure!(photo.pixels.iter().flatten().all(|v| v.is_finite()), "{}: the image has NaN or infinite pixels", path.display());
        Ok(photo)
    }

    /// Writes the image; integer formats clamp to [0, 1] and round to the nearest code.
    pub fn write(&self, path: &Path, format: Format) -> anyhow::Result<()> {
        let (w, h) = (self.width as u32, self.height as u32);
        let quantise = |v: f32, max: f32| (v.clamp(0.0, 1.0) * max).round();
        let result = match format {
            Format::Png8 => {
                let buf: Vec<u8> = self.pixels.iter().flatten().map(|&v| quantise(v, 255.0) as u8).collect();
                image::RgbImage::from_raw(w, h, buf).expect("buffer size matches").save(path).map_err(anyhow::Error::from)
            }
            Format::Png16 | Format::Tiff16 => {
                let buf: Vec<u16> = self.pixels.iter().flatten().map(|&v| quantise(v, 65535.0) as u16).collect();
                image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, buf).expect("buffer size matches").save(path).map_err(anyhow::Error::from)
            }
            Format::Exr => exr::prelude::write_rgb_file(path, self.width, self.height, |x, y| {
                let p = self.get(x, y);
                (p[0], p[1], p[2])
            })
            .map_err(anyhow::Error::from),
        };
        result.with_context(|| format!("writing {}", path.display()))
    }
}

fn read_raster(path: &Path) -> anyhow::Result<Photo> {
    let file = crate::userfile::open(path, MAX_PHOTO_BYTES)?;
    let reader = image::ImageReader::new(BufReader::new(file)).with_guessed_format().with_context(|| format!("reading {}", path.display()))?;
    let decoded = reader.decode().with_context(|| {
        format!("{} is not a readable PNG, TIFF, JPEG or EXR image (camera raw files are read by their extension: .dng, .cr2, .nef, ...)", path.display())
    })?;
    let color = decoded.color();
    let bits = (8 * color.bytes_per_pixel() as u32) / color.channel_count() as u32;
    anyhow::ensure!(bits <= 16, "{}: {bits}-bit floating-point TIFF is not supported; write it as OpenEXR", path.display());
    let rgb = decoded.to_rgb32f();
    let pixels = rgb.pixels().map(|p| p.0).collect();
    Ok(Photo { width: rgb.width() as usize, height: rgb.height() as usize, pixels, bits })
}

fn read_exr(path: &Path) -> anyhow::Result<Photo> {
    use exr::prelude::*;
    let file = crate::userfile::open(path, MAX_PHOTO_BYTES)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |size, _| Photo::new(size.width(), size.height(), 32),
            |photo: &mut Photo, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = photo.width;
                photo.pixels[pos.y() * w + pos.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_unbuffered(file)
        .with_context(|| format!("{} is not a readable OpenEXR file with R, G and B channels", path.display()))?;
    Ok(image.layer_data.channel_data.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> Photo {
        let mut p = Photo::new(7, 5, 16);
        for y in 0..5 {
            for x in 0..7 {
                p.pixels[y * 7 + x] = [x as f32 / 6.0, y as f32 / 4.0, 0.25];
            }
        }
        p
    }

    #[test]
    fn every_format_round_trips_within_its_quantisation() {
        let dir = tempfile::tempdir().unwrap();
        let src = gradient();
        for (format, tol) in [(Format::Png8, 0.5 / 255.0), (Format::Png16, 0.5 / 65535.0), (Format::Tiff16, 0.5 / 65535.0), (Format::Exr, 0.0)] {
            let path = dir.path().join(format!("g.{}", format.extension()));
            src.write(&path, format).unwrap();
            let back = Photo::read(&path).unwrap();
            assert_eq!((back.width, back.height), (7, 5));
            assert_eq!(back.bits, if format == Format::Png8 { 8 } else if format == Format::Exr { 32 } else { 16 });
            for (a, b) in src.pixels.iter().flatten().zip(back.pixels.iter().flatten()) {
                assert!((a - b).abs() <= tol as f32 + 1e-7, "{format:?}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn jpeg_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.jpg");
        let img = image::RgbImage::from_pixel(16, 8, image::Rgb([200, 100, 50]));
        img.save(&path).unwrap();
        let back = Photo::read(&path).unwrap();
        assert_eq!((back.width, back.height, back.bits), (16, 8, 8));
        assert!((back.get(3, 3)[0] - 200.0 / 255.0).abs() < 0.02);
    }

    #[test]
    fn a_file_that_is_not_an_image_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chart.png");
        std::fs::write(&path, b"wavelength_nm,r,g,b\n400,1,2,3\n").unwrap();
        let err = format!("{:#}", Photo::read(&path).unwrap_err());
        assert!(err.contains("chart.png is not a readable PNG"), "{err}");
        let exr = dir.path().join("chart.exr");
        std::fs::write(&exr, b"not an exr").unwrap();
        assert!(format!("{:#}", Photo::read(&exr).unwrap_err()).contains("not a readable OpenEXR"));
    }
}
