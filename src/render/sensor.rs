//! The sensor: what a render records per pixel. Six channels, from one path's spectral
//! radiance L_λ (W m⁻² sr⁻¹ nm⁻¹):
//!
//! ```text
//!   R, G, B = k ∫ L r_c dλ        camera raw, r_c the camera's sensitivities, k the exposure
//!   X, Y, Z = K_m ∫ L x̄ dλ, …     CIE XYZ in cd/m² (Y is the luminance, physics notes §1.1)
//! ```
//!
//! The exposure k is a given linear factor, or the camera equation's on-axis sensor exposure
//! per unit radiance, H/L = t T π / (1 + 4N²) (physics notes §1.6); the film stores radiance
//! integrals and k is applied when writing.

use crate::spectrum::xyz::K_M;
use crate::spectrum::{Observer, Sensitivities, Spectrum};

use super::film::Film;
use super::output::ExrLayer;

/// The number of channels.
pub const CHANNELS: usize = 6;
/// Channel names in order: camera R, G, B, then X, Y, Z.
pub const NAMES: [&str; CHANNELS] = ["R", "G", "B", "X", "Y", "Z"];
/// The index of luminance Y (cd/m²).
pub const LUMINANCE: usize = 4;

/// The response curves of the six channels (camera RGB as given, x̄ȳz̄ × K_m).
pub fn responses(camera: &Sensitivities, observer: Observer) -> [Spectrum; CHANNELS] {
    let cmf = observer.cmf();
    [
        camera.channels[0].clone(),
        camera.channels[1].clone(),
        camera.channels[2].clone(),
        cmf.xyz[0].scaled(K_M),
        cmf.xyz[1].scaled(K_M),
        cmf.xyz[2].scaled(K_M),
    ]
}

/// How raw camera values are scaled.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Exposure {
    /// A given linear factor k.
    Scale(f64),
    /// k = t T π / (1 + 4N²): exposure time t (s), f-number N, lens transmittance T.
    CameraEquation {
        /// f-number N.
        f_number: f64,
        /// Exposure time t in seconds.
        exposure_time_s: f64,
        /// Lens transmittance T in (0, 1].
        transmittance: f64,
    },
}

impl Exposure {
    /// The factor k.
    pub fn factor(&self) -> f64 {
        match *self {
            Exposure::Scale(k) => k,
            Exposure::CameraEquation { f_number, exposure_time_s, transmittance } => {
                exposure_time_s * transmittance * std::f64::consts::PI / (1.0 + 4.0 * f_number * f_number)
            }
        }
    }
}

/// The EXR layers of a film: `camera` (R, G, B × k), `xyz` (X, Y, Z in cd/m²), `luminance`
/// (Y), `sigma` (R, G, B × k and Y: the standard error of each pixel mean, in the units of
/// its layer), `samples` (count) and `object` (`id`: the ID of the object the pixel's primary
/// rays hit most often, 0 for none, an integer stored in f32, exact up to 2²⁴; `coverage`:
/// the fraction of its samples that hit it).
pub fn exr_layers(film: &Film<CHANNELS>, exposure: f64) -> Vec<ExrLayer> {
    let of = |values: &[[f64; CHANNELS]], k: usize, scale: f64| values.iter().map(|m| (m[k] * scale) as f32).collect::<Vec<f32>>();
    let channel = |k: usize, scale: f64| of(&film.mean, k, scale);
    let sigma = |k: usize, scale: f64| of(&film.sigma, k, scale);
    let named = |name: &str, channels: Vec<(&str, Vec<f32>)>| ExrLayer {
        name: name.to_string(),
        channels: channels.into_iter().map(|(n, v)| (n.to_string(), v)).collect(),
    };
    vec![
        named("camera", vec![("R", channel(0, exposure)), ("G", channel(1, exposure)), ("B", channel(2, exposure))]),
        named("xyz", vec![("X", channel(3, 1.0)), ("Y", channel(4, 1.0)), ("Z", channel(5, 1.0))]),
        named("luminance", vec![("Y", channel(LUMINANCE, 1.0))]),
        named("sigma", vec![("R", sigma(0, exposure)), ("G", sigma(1, exposure)), ("B", sigma(2, exposure)), ("Y", sigma(LUMINANCE, 1.0))]),
        named("samples", vec![("N", film.samples.iter().map(|&n| n as f32).collect())]),
        named("object", vec![("id", film.object.iter().map(|o| o.id as f32).collect()), ("coverage", film.object.iter().map(|o| o.coverage).collect())]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_equation_on_axis() {
        // π/(1 + 4N²) at f/2, 1 s, T = 1.
        let k = Exposure::CameraEquation { f_number: 2.0, exposure_time_s: 1.0, transmittance: 1.0 }.factor();
        assert!((k - std::f64::consts::PI / 17.0).abs() < 1e-15);
        assert_eq!(Exposure::Scale(0.5).factor(), 0.5);
    }
}
