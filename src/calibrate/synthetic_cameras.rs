//! Synthetic cameras unlike the measured ones of `data/cameras/` (issue 14, item 3): the
//! kinds of sensor a user brings that a prior learned from one campaign of DSLRs has not
//! seen. Each channel is a sum of lobes, asymmetric Gaussians
//!
//! ```text
//! r(λ) = Σ_j h_j exp(−(λ − μ_j)² / 2σ_j²),  σ_j = σ_left for λ < μ_j, σ_right above,
//! ```
//!
//! tabulated every 5 nm over 380–780 nm (the range of `data/cameras/`), zero outside.
//!
//! * a layered (Foveon-like) sensor: broad, heavily overlapping curves, since the channels
//!   are depths in silicon, not dyes;
//! * a phone: narrow dyes and a sharp infrared-cut filter;
//! * a machine-vision camera without an IR-cut filter: the dyes turn transparent above
//!   ~700 nm, so every channel has an infrared tail;
//! * a typical DSLR shape with every peak shifted by +20 nm and by −20 nm;
//! * strong secondary lobes (the red dye's blue leak and the blue dye's green leak made
//!   several times larger than in the measured set).

use crate::spectrum::{Outside, Sensitivities, Spectrum};

/// One asymmetric Gaussian lobe: centre (nm), σ below and above the centre (nm), height.
type Lobe = (f64, f64, f64, f64);

fn lobes(l: f64, lobes: &[Lobe]) -> f64 {
    lobes.iter().map(|&(mu, left, right, h)| h * (-0.5 * ((l - mu) / if l < mu { left } else { right }).powi(2)).exp()).sum()
}

/// A camera from red, green and blue lobes, times `filter(λ)` (an IR-cut edge or 1).
fn camera(channels: [&[Lobe]; 3], filter: impl Fn(f64) -> f64) -> Sensitivities {
    let wavelengths: Vec<f64> = (0..=80).map(|i| 380.0 + 5.0 * i as f64).collect();
    let channel = |c: usize| Spectrum::from_fn(wavelengths.clone(), Outside::Zero, |l| lobes(l, channels[c]) * filter(l)).expect("finite positive tables");
    Sensitivities { channels: [channel(0), channel(1), channel(2)] }
}

/// A smooth IR-cut edge: transmission 1/2 at `edge` nm, 10–90 % over about 4.4 `width` nm.
fn ir_cut(edge: f64, width: f64) -> impl Fn(f64) -> f64 {
    move |l| 1.0 / (1.0 + ((l - edge) / width).exp())
}

/// A typical DSLR's lobes with every centre shifted by `shift` nm.
fn typical(shift: f64) -> [Vec<Lobe>; 3] {
    let s = |lobes: &[Lobe]| lobes.iter().map(|&(mu, a, b, h)| (mu + shift, a, b, h)).collect::<Vec<_>>();
    [s(&[(600.0, 25.0, 35.0, 0.75), (450.0, 25.0, 25.0, 0.05)]), s(&[(535.0, 35.0, 40.0, 1.0)]), s(&[(460.0, 25.0, 40.0, 0.85)])]
}

/// The synthetic out-of-family cameras, `(name, curves)`, in a fixed order.
pub fn cameras() -> Vec<(String, Sensitivities)> {
    let plus = typical(20.0);
    let minus = typical(-20.0);
    let shifted = |t: &[Vec<Lobe>; 3]| camera([&t[0], &t[1], &t[2]], ir_cut(680.0, 8.0));
    vec![
        ("layered sensor".into(), camera([&[(610.0, 90.0, 80.0, 0.8)], &[(545.0, 70.0, 90.0, 0.9)], &[(450.0, 40.0, 90.0, 1.0)]], ir_cut(700.0, 10.0))),
        ("phone, narrow".into(), camera([&[(605.0, 16.0, 20.0, 0.7)], &[(535.0, 20.0, 22.0, 1.0)], &[(455.0, 16.0, 20.0, 0.8)]], ir_cut(650.0, 5.0))),
        (
            "machine vision, IR tail".into(),
            camera(
                [
                    &[(610.0, 30.0, 60.0, 0.8), (790.0, 80.0, 80.0, 0.5)],
                    &[(540.0, 35.0, 35.0, 1.0), (800.0, 70.0, 80.0, 0.45)],
                    &[(465.0, 30.0, 35.0, 0.9), (810.0, 70.0, 80.0, 0.4)],
                ],
                |_| 1.0,
            ),
        ),
        ("peaks +20 nm".into(), shifted(&plus)),
        ("peaks −20 nm".into(), shifted(&minus)),
        (
            "secondary lobes".into(),
            camera(
                [
                    &[(600.0, 25.0, 35.0, 0.75), (445.0, 20.0, 25.0, 0.3)],
                    &[(535.0, 35.0, 40.0, 1.0), (420.0, 15.0, 15.0, 0.15)],
                    &[(460.0, 25.0, 40.0, 0.85), (590.0, 25.0, 25.0, 0.2)],
                ],
                ir_cut(680.0, 8.0),
            ),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::cameras::camera_files;
    use crate::calibrate::cameras::{TWIN_DISTANCE, distance};
    use crate::calibrate::grid::Grid;
    use std::path::Path;

    /// Every synthetic camera is out of the measured family: farther than four times the
    /// twin distance from every camera of `data/cameras/`, and positive on the grid.
    #[test]
    fn the_synthetic_cameras_are_unlike_every_measured_one() {
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let files = camera_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"))).unwrap();
        let measured: Vec<Sensitivities> = files.iter().map(|f| Sensitivities::read_csv(f).unwrap()).collect();
        let synthetic = cameras();
        assert_eq!(synthetic.len(), 6);
        for (name, cam) in &synthetic {
            assert!(cam.channels.iter().all(|c| grid.sample(c).iter().all(|v| *v >= 0.0) && c.max_value() > 0.1), "{name}");
            let nearest = measured.iter().map(|m| distance(m, cam, &grid)).fold(f64::INFINITY, f64::min);
            assert!(nearest > 4.0 * TWIN_DISTANCE, "{name}: nearest measured camera at {nearest}");
        }
    }
}
