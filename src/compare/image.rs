//! Images as the comparison sees them: linear values in named channel planes (camera raw R,
//! G, B, or luminance Y), with an optional per-pixel variance of each value (the variance of
//! a render's Monte Carlo estimate, or a photo's sensor noise). Construction checks every
//! plane's length and that variances are finite and non-negative; [`Image::read_render_exr`]
//! reads the EXR the render stage writes.

use std::path::Path;

use anyhow::Context as _;

/// A linear image: `width × height` pixels, row-major, in named channels of f64.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channel names in order (`R`, `G`, `B`; or `Y`).
    pub names: Vec<String>,
    /// One row-major plane of values per channel.
    pub planes: Vec<Vec<f64>>,
    /// The variance of each value, one plane per channel, if known.
    pub variance: Option<Vec<Vec<f64>>>,
}

impl Image {
    /// An image of the named planes `(name, values)`, each `width × height` long.
    pub fn new(width: u32, height: u32, channels: Vec<(&str, Vec<f64>)>) -> anyhow::Result<Image> {
        anyhow::ensure!(width > 0 && height > 0, "an image of {width}×{height} pixels has no pixel");
        anyhow::ensure!(!channels.is_empty(), "an image needs at least one channel");
        let n = width as usize * height as usize;
        for (name, values) in &channels {
            anyhow::ensure!(values.len() == n, "channel {name}: {} values for a {width}×{height} image ({n} expected)", values.len());
        }
        let (names, planes) = channels.into_iter().map(|(name, v)| (name.to_string(), v)).unzip();
        Ok(Image { width, height, names, planes, variance: None })
    }

    /// [`Image::new`] from f32 planes (as an EXR holds them).
    pub fn from_f32(width: u32, height: u32, channels: Vec<(&str, Vec<f32>)>) -> anyhow::Result<Image> {
        Image::new(width, height, channels.into_iter().map(|(name, v)| (name, v.into_iter().map(f64::from).collect())).collect())
    }

    /// This image with per-value variances, one plane per channel in channel order.
    pub fn with_variance(mut self, variance: Vec<Vec<f64>>) -> anyhow::Result<Image> {
        anyhow::ensure!(
            variance.len() == self.planes.len(),
            "{} variance planes for an image of {} channels ({})",
            variance.len(),
            self.planes.len(),
            self.names.join(", ")
        );
        for (name, plane) in self.names.iter().zip(&variance) {
            anyhow::ensure!(plane.len() == self.pixels(), "variance of channel {name}: {} values for a {}×{} image", plane.len(), self.width, self.height);
            if let Some(i) = plane.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                let (x, y) = self.xy(i);
                anyhow::bail!("variance of channel {name} at pixel ({x}, {y}) is {}: a variance must be finite and ≥ 0", plane[i]);
            }
        }
        self.variance = Some(variance);
        Ok(self)
    }

    /// The number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The (x, y) of row-major pixel index `i`.
    pub fn xy(&self, i: usize) -> (usize, usize) {
        (i % self.width as usize, i / self.width as usize)
    }

    /// `width×height` for messages.
    pub fn size(&self) -> String {
        format!("{}×{}", self.width, self.height)
    }

    /// The channel names joined for messages (`R, G, B`).
    pub fn channel_list(&self) -> String {
        self.names.join(", ")
    }

    /// The pixels x ∈ [x0, x1), y ∈ [y0, y1) (within the image) as an image, variance
    /// included.
    pub fn crop(&self, [x0, y0, x1, y1]: [u32; 4]) -> Image {
        assert!(x0 < x1 && y0 < y1 && x1 <= self.width && y1 <= self.height, "crop {x0}..{x1} × {y0}..{y1} of a {} image", self.size());
        let w = self.width as usize;
        let cut = |plane: &Vec<f64>| (y0 as usize..y1 as usize).flat_map(|y| plane[y * w + x0 as usize..y * w + x1 as usize].iter().copied()).collect();
        Image {
            width: x1 - x0,
            height: y1 - y0,
            names: self.names.clone(),
            planes: self.planes.iter().map(cut).collect(),
            variance: self.variance.as_ref().map(|v| v.iter().map(cut).collect()),
        }
    }

    /// Reads the render stage's EXR (`src/render/sensor.rs`, `exr_layers`): the `camera`
    /// layer (R, G, B) and the `luminance` layer (Y) as two images. Each gets, as variances
    /// σ² (in f64, where the squares of f32 values near 1e±30 still fit), the planes of the
    /// `sigma` layer (standard errors σ, R, G, B and Y) whose channel names match its own; an
    /// image whose channels the layer lacks has no variance.
    pub fn read_render_exr(path: &Path) -> anyhow::Result<RenderExr> {
        use exr::prelude::*;
        let image = read_render_layers(path)?;
        let layer = |name: &str| {
            image
                .layer_data
                .iter()
                .find(|l| l.attributes.layer_name.as_ref().map(|n| n.to_string()).as_deref() == Some(name))
                .with_context(|| format!("{}: no layer {name:?} (is it a photomatch render?)", path.display()))
        };
        let channel = |layer: &Layer<AnyChannels<FlatSamples>>, name: &str| -> Option<Vec<f32>> {
            layer.channel_data.list.iter().find(|c| c.name.to_string() == name).map(|c| c.sample_data.values_as_f32().collect())
        };
        let size = layer("camera")?.size;
        let (w, h) = (size.0 as u32, size.1 as u32);
        let sigma = layer("sigma")?;
        // The glob import shadows this module's `Image`, hence `Self`.
        let load = |layer_name: &str, names: &[&str]| -> anyhow::Result<Self> {
            let l = layer(layer_name)?;
            let planes = names
                .iter()
                .map(|n| channel(l, n).map(|v| (*n, v)).with_context(|| format!("{}: layer {layer_name:?} has no channel {n}", path.display())))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let img = Self::from_f32(w, h, planes).with_context(|| format!("{}: layer {layer_name:?}", path.display()))?;
            let var: Option<Vec<Vec<f64>>> = names.iter().map(|n| channel(sigma, n).map(|v| v.into_iter().map(|s| f64::from(s).powi(2)).collect())).collect();
            match var {
                Some(var) => img.with_variance(var).with_context(|| format!("{}: layer \"sigma\"", path.display())),
                None => Ok(img),
            }
        };
        Ok(RenderExr { camera: load("camera", &["R", "G", "B"])?, luminance: load("luminance", &["Y"])? })
    }
}

/// The two images of a render EXR.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderExr {
    /// Camera raw R, G, B (× the render's exposure) with the variance of its Monte Carlo
    /// estimate.
    pub camera: Image,
    /// Luminance Y (cd/m²) with the variance of its Monte Carlo estimate.
    pub luminance: Image,
}

/// Every layer of a render EXR `path` (read through [`crate::userfile`] with the photo size
/// limit), for the readers of its layers.
pub(crate) fn read_render_layers(path: &Path) -> anyhow::Result<exr::image::FlatImage> {
    use exr::prelude::*;
    let file = crate::userfile::open(path, crate::calibrate::photo::MAX_PHOTO_BYTES)?;
    read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_unbuffered(file)
        .with_context(|| format!("reading the render EXR {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_of_the_wrong_length_or_bad_variance_are_errors_naming_the_channel() {
        let e = Image::new(2, 2, vec![("R", vec![0.0; 4]), ("G", vec![0.0; 3])]).unwrap_err().to_string();
        assert!(e.contains("channel G: 3 values for a 2×2 image (4 expected)"), "{e}");
        assert!(Image::new(0, 2, vec![("Y", vec![])]).is_err());
        assert!(Image::new(1, 1, vec![]).is_err());
        let img = Image::new(2, 1, vec![("Y", vec![1.0, 2.0])]).unwrap();
        let e = img.clone().with_variance(vec![vec![0.1, -1.0]]).unwrap_err().to_string();
        assert!(e.contains("variance of channel Y at pixel (1, 0) is -1"), "{e}");
        assert!(img.clone().with_variance(vec![vec![0.1, f64::NAN]]).is_err());
        assert!(img.clone().with_variance(vec![vec![0.1]]).is_err());
        assert!(img.clone().with_variance(vec![vec![0.1, 0.2], vec![0.1, 0.2]]).is_err());
        let img = img.with_variance(vec![vec![0.1, 0.0]]).unwrap();
        assert_eq!(img.variance, Some(vec![vec![0.1, 0.0]]));
        let crop = img.crop([1, 0, 2, 1]);
        assert_eq!((crop.size(), crop.planes, crop.variance), ("1×1".to_string(), vec![vec![2.0]], Some(vec![vec![0.0]])));
    }

    /// A film written by the renderer's own EXR writer reads back: camera RGB and luminance,
    /// each with the variance σ² of its σ (camera σ × the exposure, as its values), also
    /// where σ² leaves the range of f32.
    #[test]
    fn reads_the_render_stages_exr() {
        use crate::render::film::Film;
        use crate::render::object_id::PixelObject;
        use crate::render::sensor::{CHANNELS, exr_layers};
        let film = Film::<CHANNELS> {
            width: 2,
            height: 1,
            spp: 4,
            samples: vec![4; 2],
            mean: vec![[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [0.5; 6]],
            sigma: vec![[0.5, 0.25, 1e30, 0.0, 0.5, 0.0], [1e-30, 0.0, 0.0, 0.0, 0.25, 0.0]],
            object: vec![PixelObject { id: 1, coverage: 1.0 }; 2],
            peak: vec![[2.0; 6], [1.0; 6]],
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("render.exr");
        crate::render::output::write_exr_file(&path, 2, 1, exr_layers(&film, 2.0)).unwrap();
        let exr = Image::read_render_exr(&path).unwrap();
        assert_eq!(exr.camera.names, ["R", "G", "B"]);
        assert_eq!(exr.camera.planes, vec![vec![2.0, 1.0], vec![4.0, 1.0], vec![6.0, 1.0]]);
        let camera_var = exr.camera.variance.unwrap();
        assert_eq!(camera_var[..2], [vec![1.0, f64::from(2e-30f32).powi(2)], vec![0.25, 0.0]]);
        assert_eq!(camera_var[2], vec![f64::from(2e30f32).powi(2), 0.0]);
        assert_eq!(exr.luminance.planes, vec![vec![5.0, 0.5]]);
        assert_eq!(exr.luminance.variance, Some(vec![vec![0.25, 0.0625]]));
        let e = Image::read_render_exr(&dir.path().join("missing.exr")).unwrap_err();
        assert!(format!("{e:#}").contains("missing.exr"), "{e:#}");
    }
}
