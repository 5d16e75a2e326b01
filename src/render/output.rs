//! Image outputs: a multi-layer OpenEXR file (the `exr` crate) and an sRGB PNG preview with
//! a stated exposure.

use std::io::{Seek, Write};
use std::path::Path;

use anyhow::Context as _;
use exr::prelude::*;

/// One EXR layer: a name and named f32 channels, each row-major, width × height.
pub struct ExrLayer {
    /// Layer name (`"camera"`, `"xyz"`, ...).
    pub name: String,
    /// (channel name, values).
    pub channels: Vec<(String, Vec<f32>)>,
}

/// Writes `layers` as one multi-part EXR (lossless ZIP compression) to `out`.
pub fn write_exr(out: impl Write + Seek, width: u32, height: u32, layers: Vec<ExrLayer>) -> anyhow::Result<()> {
    let size = Vec2(width as usize, height as usize);
    let layers: Vec<_> = layers
        .into_iter()
        .map(|l| {
            let channels: Vec<AnyChannel<FlatSamples>> =
                l.channels.into_iter().map(|(name, v)| AnyChannel::new(name.as_str(), FlatSamples::F32(v))).collect();
            Layer::new(size, LayerAttributes::named(l.name.as_str()), Encoding::SMALL_LOSSLESS, AnyChannels::sort(channels.into()))
        })
        .collect();
    let image = Image::from_layers(ImageAttributes::new(IntegerBounds::from_dimensions(size)), layers);
    image.write().to_buffered(out).context("encoding the EXR image")
}

/// Writes [`write_exr`] output to `path`.
pub fn write_exr_file(path: &Path, width: u32, height: u32, layers: Vec<ExrLayer>) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    write_exr(std::io::BufWriter::new(file), width, height, layers).with_context(|| format!("writing {}", path.display()))
}

/// CIE XYZ → linear sRGB (IEC 61966-2-1, D65 white).
const XYZ_TO_SRGB: [[f64; 3]; 3] = [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]];

/// The sRGB transfer function of a linear value in [0, 1].
fn srgb_encode(v: f64) -> f64 {
    if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// The exposure that maps the mean luminance of `xyz` to 0.18 (mid grey), or 1 for a black
/// image. Its unit is 1/(unit of Y).
pub fn auto_exposure(xyz: &[[f64; 3]]) -> f64 {
    let mean = xyz.iter().map(|p| p[1]).sum::<f64>() / xyz.len().max(1) as f64;
    if mean > 0.0 && mean.is_finite() { 0.18 / mean } else { 1.0 }
}

/// Writes an 8-bit sRGB PNG of `xyz` (row-major) scaled by `exposure`: linear sRGB =
/// M · exposure · XYZ, clipped to [0, 1], then sRGB-encoded. No white balance, no tone map.
pub fn write_png_preview(path: &Path, width: u32, height: u32, xyz: &[[f64; 3]], exposure: f64) -> anyhow::Result<()> {
    let mut img = image::RgbImage::new(width, height);
    for (i, p) in img.pixels_mut().enumerate() {
        let c = xyz[i].map(|v| v * exposure);
        let rgb: [u8; 3] = std::array::from_fn(|k| {
            let lin = XYZ_TO_SRGB[k][0] * c[0] + XYZ_TO_SRGB[k][1] * c[1] + XYZ_TO_SRGB[k][2] * c[2];
            (srgb_encode(lin.clamp(0.0, 1.0)) * 255.0).round() as u8
        });
        *p = image::Rgb(rgb);
    }
    img.save(path).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file reads back with the exr crate: layers, channel names and values intact.
    #[test]
    fn exr_round_trips_layers_and_values() {
        let mut buf = std::io::Cursor::new(Vec::new());
        let layers = vec![
            ExrLayer { name: "camera".into(), channels: vec![("R".into(), vec![1.0, 2.0]), ("G".into(), vec![3.0, 4.0]), ("B".into(), vec![5.0, 6.5])] },
            ExrLayer { name: "luminance".into(), channels: vec![("Y".into(), vec![0.25, 1e6])] },
        ];
        write_exr(&mut buf, 2, 1, layers).unwrap();
        let bytes = buf.into_inner();
        let image = read().no_deep_data().largest_resolution_level().all_channels().all_layers().all_attributes().from_buffered(std::io::Cursor::new(bytes)).unwrap();
        assert_eq!(image.layer_data.len(), 2);
        let lum = image.layer_data.iter().find(|l| l.attributes.layer_name.as_ref().map(|n| n.to_string()) == Some("luminance".into())).unwrap();
        assert_eq!(lum.channel_data.list[0].sample_data.values_as_f32().collect::<Vec<_>>(), vec![0.25, 1e6]);
    }

    #[test]
    fn srgb_white_and_exposure() {
        // D65 white with Y = 1 maps to sRGB (1, 1, 1).
        let d65 = [0.95047, 1.0, 1.08883];
        for row in XYZ_TO_SRGB {
            let lin: f64 = (0..3).map(|j| row[j] * d65[j]).sum();
            assert!((lin - 1.0).abs() < 2e-3);
        }
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-12 && (srgb_encode(0.5) - 0.7354).abs() < 1e-4);
        assert!((auto_exposure(&[[0.0, 2.0, 0.0], [0.0, 4.0, 0.0]]) - 0.06).abs() < 1e-15);
        assert_eq!(auto_exposure(&[[0.0; 3]]), 1.0);
    }
}
