//! Materials: the BSDF interface ([`bxdf`]) and one file per material behind it. A scene
//! declares a [`Material`] (its spectra and numbers); [`Material::prepare`] binds its spectra
//! to a spectral representation, and at each hit [`PreparedMaterial::bsdf`] evaluates them
//! at the path's wavelengths and gives the [`Bsdf`] the integrator scatters with, through the
//! [`BxDF`] interface only.
//!
//! # Adding a material
//! One file here with its scene-level parameters and its per-hit `BxDF` implementation, a
//! variant in [`Material`] and [`Bsdf`] (with its arms in this file's matches), and its
//! manifest section in `crate::manifest::material`.
//!
//! # The materials
//! - [`lambertian`]: f = R/π.
//! - [`phong`]: Lafortune–Willems, reciprocal and energy-conserving (ρ_d + ρ_s ≤ 1).
//! - [`phong_notes`]: the 1998 notes' form, not reciprocal (a warning when used).
//! - [`mirror`]: a delta lobe, R_s(λ) or a conductor's Fresnel reflectance from n, k.
//! - [`dielectric`]: glass, Fresnel reflection and Snell refraction, dispersive when its
//!   index of refraction ([`ior`]) varies with λ.
//! - [`rough_conductor`]: GGX or Beckmann microfacets with a conductor's Fresnel from n, k
//!   (measured tables in [`metals`]).
//! - [`rough_plastic`]: a diffuse base under a rough dielectric coating.
//!
//! Shared pieces: [`glossy`] (the Phong lobe's robust kernels and the mirror cap),
//! [`microfacet`] (the distributions and their visible-normal samplers), [`fresnel`];
//! [`inspect`] measures a material for `photomatch brdf`.

pub mod bxdf;
pub mod dielectric;
pub mod fresnel;
pub mod glossy;
pub mod inspect;
pub mod ior;
pub mod lambertian;
pub mod metals;
pub mod microfacet;
pub mod mirror;
pub mod phong;
pub mod phong_notes;
pub mod rough_conductor;
pub mod rough_plastic;

use std::borrow::Cow;

use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use bxdf::{BsdfSample, BxDF, Flags, SpectralValue};

use self::dielectric::{Dielectric, Transport};
use self::ior::{Ior, IorError};
use self::lambertian::Lambertian;
use self::microfacet::Microfacet;
use self::mirror::{Mirror, MirrorParams};
use self::phong::{LafortuneWillems, Phong, PhongParams};
use self::phong_notes::Notes;
use self::rough_conductor::{RoughConductor, RoughConductorParams};
use self::rough_plastic::{RoughPlastic, RoughPlasticParams};
use super::spectral::{Lookup, PathLambdas, SpectralSetup};
use crate::spectrum::{Nm, Spectrum};

/// A material as a scene declares it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Material {
    /// Ideal diffuse reflection f = R/π.
    Lambertian {
        /// R(λ) ∈ [0, 1].
        reflectance: Spectrum,
    },
    /// Lafortune–Willems Phong.
    Phong(PhongParams),
    /// The notes' Phong (not reciprocal).
    PhongNotes(PhongParams),
    /// The ideal mirror.
    Mirror(MirrorParams),
    /// A smooth dielectric (glass), lossless.
    Glass {
        /// n(λ) relative to the surrounding medium.
        ior: Ior,
    },
    /// A rough metal (microfacets with a conductor's Fresnel).
    RoughConductor(RoughConductorParams),
    /// A diffuse base under a rough dielectric coating.
    RoughPlastic(RoughPlasticParams),
}

/// Why a material cannot be rendered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// A reflectance outside [0, 1] would create energy (or is given in percent).
    #[error("{what} {value} at {nm} nm is outside [0, 1]; reflectances are fractions, not percent")]
    Reflectance {
        /// Which reflectance.
        what: &'static str,
        /// The offending wavelength.
        nm: Nm,
        /// The offending value.
        value: f64,
    },
    /// ρ_d + ρ_s > 1: the surface would reflect more than it receives.
    #[error("diffuse + specular = {sum} at {nm} nm exceeds 1, so the surface would reflect more light than it receives; lower one of them")]
    Energy {
        /// The offending wavelength.
        nm: Nm,
        /// ρ_d + ρ_s there.
        sum: f64,
    },
    /// A Phong exponent must be a finite number ≥ 0.
    #[error("exponent {0} must be finite and ≥ 0 (0 is a wide lobe, 10⁷ nearly a mirror)")]
    Exponent(f64),
    /// A conductor's index: n > 0, k ≥ 0.
    #[error("conductor {what} = {value} at {nm} nm is out of range (n must be > 0, k ≥ 0)")]
    Index {
        /// `n` or `k`.
        what: &'static str,
        /// The offending wavelength.
        nm: Nm,
        /// The offending value.
        value: f64,
    },
    /// A glass's index of refraction out of range.
    #[error(transparent)]
    Ior(#[from] IorError),
    /// A microfacet roughness α must be in (0, 1].
    #[error("roughness {0} must be in (0, 1] (α: 0.01 is nearly smooth, 1 very rough)")]
    Roughness(f64),
    /// A coating's index of refraction must be finite and > 1.
    #[error("ior {0} must be finite and greater than 1 (1.5 for most plastics and varnishes)")]
    CoatingIor(f64),
}

/// The first tabulated wavelength where `bad(value)`, as (nm, value).
fn find(s: &Spectrum, bad: impl Fn(f64) -> bool) -> Option<(Nm, f64)> {
    s.wavelengths().iter().zip(s.values()).find(|(_, v)| bad(**v)).map(|(&nm, &v)| (nm, v))
}

/// Checks that `s` is a reflectance in [0, 1].
fn reflectance(what: &'static str, s: &Spectrum) -> Result<(), MaterialError> {
    match find(s, |v| !(0.0..=1.0).contains(&v)) {
        Some((nm, value)) => Err(MaterialError::Reflectance { what, nm, value }),
        None => Ok(()),
    }
}

/// Checks a conductor's index: n > 0, k ≥ 0 at every tabulated wavelength.
fn conductor_index(n: &Spectrum, k: &Spectrum) -> Result<(), MaterialError> {
    match (find(n, |v| v <= 0.0), find(k, |v| v < 0.0)) {
        (Some((nm, value)), _) => Err(MaterialError::Index { what: "n", nm, value }),
        (_, Some((nm, value))) => Err(MaterialError::Index { what: "k", nm, value }),
        _ => Ok(()),
    }
}

/// Checks a microfacet roughness α ∈ (0, 1].
fn roughness(alpha: f64) -> Result<(), MaterialError> {
    if alpha > 0.0 && alpha <= 1.0 { Ok(()) } else { Err(MaterialError::Roughness(alpha)) }
}

/// How far ρ_d + ρ_s may exceed 1 for rounding (0.3 + 0.7 written as two decimals).
const ENERGY_SLACK: f64 = 1e-12;

impl Material {
    /// A Lambertian material of reflectance R(λ).
    pub fn lambertian(reflectance: Spectrum) -> Material {
        Material::Lambertian { reflectance }
    }

    /// Checks that the material conserves energy and its numbers are in range.
    pub fn check(&self) -> Result<(), MaterialError> {
        match self {
            Material::Lambertian { reflectance: r } => reflectance("reflectance", r),
            Material::Phong(p) | Material::PhongNotes(p) => {
                reflectance("diffuse reflectance", &p.diffuse)?;
                reflectance("specular reflectance", &p.specular)?;
                if !(p.exponent >= 0.0 && p.exponent.is_finite()) {
                    return Err(MaterialError::Exponent(p.exponent));
                }
                // Both are linear between their samples: the sum peaks at one of them (the
                // shortest such wavelength is reported).
                let mut knots: Vec<Nm> = p.diffuse.wavelengths().iter().chain(p.specular.wavelengths()).copied().collect();
                knots.sort_by(f64::total_cmp);
                let sums = knots.into_iter().map(|nm| (nm, p.diffuse.eval(nm) + p.specular.eval(nm)));
                let peak = sums.reduce(|best, x| if x.1 > best.1 { x } else { best });
                match peak {
                    Some((nm, sum)) if sum > 1.0 + ENERGY_SLACK => Err(MaterialError::Energy { nm, sum }),
                    _ => Ok(()),
                }
            }
            Material::Mirror(MirrorParams::Reflectance(r)) => reflectance("mirror reflectance", r),
            Material::Mirror(MirrorParams::Conductor { n, k }) => conductor_index(n, k),
            Material::RoughConductor(p) => {
                roughness(p.roughness)?;
                conductor_index(&p.n, &p.k)
            }
            Material::RoughPlastic(p) => {
                roughness(p.roughness)?;
                if !(p.ior > 1.0 && p.ior.is_finite()) {
                    return Err(MaterialError::CoatingIor(p.ior));
                }
                reflectance("diffuse reflectance", &p.diffuse)
            }
            Material::Glass { ior } => Ok(ior.check()?),
        }
    }

    /// Logs what a user should know about rendering the material named `name`: that
    /// `phong_notes` is not reciprocal, and that an exponent above the cap is a mirror.
    pub fn log_choices(&self, name: &str) {
        if let Material::PhongNotes(_) = self {
            tracing::warn!("material {name:?}: phong_notes is the 1998 notes' lobe, which is not reciprocal (f changes by cosθ_o/cosθ_i when light and view swap); it is kept to rerun the original study, and `phong` is the physically based form");
        }
        if let Material::Phong(p) | Material::PhongNotes(p) = self
            && p.exponent > glossy::MIRROR_CAP
        {
            tracing::warn!("material {name:?}: exponent {} is above {:e}, where the lobe is narrower than f32 resolves; its glossy lobe is rendered as the mirror it tends to", p.exponent, glossy::MIRROR_CAP);
        }
        if let Material::Glass { ior } = self
            && ior.is_dispersive()
        {
            tracing::info!("material {name:?}: dispersive glass (n = {:.4} at 450 nm, {:.4} at 650 nm); a path that meets it keeps one wavelength from there on", ior.at(450.0), ior.at(650.0));
        }
    }

    /// The reflectance spectra (factors in [0, 1] that multiply light at a bounce) of the
    /// material, for choosing a bin count ([`crate::spectrum::bin_choice`]): a glass's
    /// index and a conductor's n and k are not reflectances (their Fresnel factor is
    /// smooth in wavelength for the metals and glasses shipped) and are left out.
    pub fn reflectances(&self) -> Vec<&Spectrum> {
        match self {
            Material::Lambertian { reflectance } | Material::Mirror(MirrorParams::Reflectance(reflectance)) => vec![reflectance],
            Material::Phong(p) | Material::PhongNotes(p) => vec![&p.diffuse, &p.specular],
            Material::RoughPlastic(p) => vec![&p.diffuse],
            Material::Mirror(MirrorParams::Conductor { .. }) | Material::Glass { .. } | Material::RoughConductor(_) => vec![],
        }
    }

    /// Every flag a BSDF of this material may have, at any wavelength: what the scene
    /// analysis ([`crate::render::analysis`]) knows before any path is traced. A superset of
    /// each [`Bsdf::flags`] (a Phong whose diffuse reflectance is 0 somewhere has no diffuse
    /// lobe there; one above [`glossy::MIRROR_CAP`] has a delta lobe instead of a glossy one).
    pub fn possible_flags(&self) -> Flags {
        let (reflect, diffuse, glossy, delta) = (Flags::REFLECTION, Flags::DIFFUSE, Flags::GLOSSY, Flags::SPECULAR);
        match self {
            Material::Lambertian { .. } => reflect | diffuse,
            Material::Phong(p) | Material::PhongNotes(p) => reflect | diffuse | if p.exponent > glossy::MIRROR_CAP { delta } else { glossy },
            Material::Mirror(_) => reflect | delta,
            Material::Glass { ior } => {
                let flags = reflect | Flags::TRANSMISSION | delta;
                if ior.is_dispersive() { flags | Flags::WAVELENGTH_DEPENDENT } else { flags }
            }
            Material::RoughConductor(_) => reflect | glossy,
            Material::RoughPlastic(_) => reflect | diffuse | glossy,
        }
    }

    /// The model's name, for the log and the render record: `lambertian`, `phong`,
    /// `phong_notes`, `mirror`, `conductor mirror`, `glass`, `dispersive glass`,
    /// `rough conductor (ggx)`, `rough plastic (beckmann)`, ...
    pub fn model(&self) -> &'static str {
        use self::microfacet::Distribution::{Beckmann, Ggx};
        match self {
            Material::Lambertian { .. } => "lambertian",
            Material::Phong(_) => "phong",
            Material::PhongNotes(_) => "phong_notes",
            Material::Mirror(MirrorParams::Reflectance(_)) => "mirror",
            Material::Mirror(MirrorParams::Conductor { .. }) => "conductor mirror",
            Material::Glass { ior } => if ior.is_dispersive() { "dispersive glass" } else { "glass" },
            Material::RoughConductor(p) => match p.distribution {
                Ggx => "rough conductor (ggx)",
                Beckmann => "rough conductor (beckmann)",
            },
            Material::RoughPlastic(p) => match p.distribution {
                Ggx => "rough plastic (ggx)",
                Beckmann => "rough plastic (beckmann)",
            },
        }
    }

    /// The spectra a hit evaluates, in the order [`PreparedMaterial::bsdf`] reads them (a
    /// glass's index, a formula, as its table).
    fn spectra(&self) -> Vec<Cow<'_, Spectrum>> {
        match self {
            Material::Lambertian { reflectance } => vec![Cow::Borrowed(reflectance)],
            Material::Phong(p) | Material::PhongNotes(p) => vec![Cow::Borrowed(&p.diffuse), Cow::Borrowed(&p.specular)],
            Material::Mirror(MirrorParams::Reflectance(r)) => vec![Cow::Borrowed(r)],
            Material::Mirror(MirrorParams::Conductor { n, k }) => vec![Cow::Borrowed(n), Cow::Borrowed(k)],
            Material::Glass { ior } => vec![Cow::Owned(ior.spectrum())],
            Material::RoughConductor(p) => vec![Cow::Borrowed(&p.n), Cow::Borrowed(&p.k)],
            Material::RoughPlastic(p) => vec![Cow::Borrowed(&p.diffuse)],
        }
    }

    /// The material with its spectra prepared for `setup`.
    pub fn prepare<const N: usize, const K: usize>(&self, setup: &SpectralSetup<N, K>) -> PreparedMaterial<N> {
        PreparedMaterial { material: self.clone(), spectra: self.spectra().iter().map(|s| setup.lookup(s)).collect() }
    }
}

/// A material whose spectra are prepared for one spectral representation.
#[derive(Clone, Debug)]
pub struct PreparedMaterial<const N: usize> {
    material: Material,
    spectra: Vec<Lookup<N>>,
}

impl<const N: usize> PreparedMaterial<N> {
    /// The BSDF at a hit on a path with wavelengths `lambdas`.
    pub fn bsdf<const K: usize>(&self, setup: &SpectralSetup<N, K>, lambdas: &PathLambdas) -> Bsdf<N> {
        let at = |i: usize| setup.eval(&self.spectra[i], lambdas);
        match &self.material {
            Material::Lambertian { .. } => Bsdf::Lambertian(Lambertian { reflectance: at(0) }),
            Material::Phong(p) => Bsdf::Phong(Phong::new(at(0), at(1), p.exponent)),
            Material::PhongNotes(p) => Bsdf::PhongNotes(Phong::new(at(0), at(1), p.exponent)),
            Material::Mirror(MirrorParams::Reflectance(_)) => Bsdf::Mirror(Mirror::Reflectance(at(0))),
            Material::Mirror(MirrorParams::Conductor { .. }) => Bsdf::Mirror(Mirror::Conductor { n: at(0), k: at(1) }),
            Material::Glass { ior } => Bsdf::Glass(Dielectric::new(at(0), ior.is_dispersive())),
            Material::RoughConductor(p) => Bsdf::RoughConductor(RoughConductor { microfacet: Microfacet { distribution: p.distribution, alpha: p.roughness }, n: at(0), k: at(1) }),
            Material::RoughPlastic(p) => Bsdf::RoughPlastic(RoughPlastic::new(Microfacet { distribution: p.distribution, alpha: p.roughness }, p.ior, at(0))),
        }
    }
}

/// Any material's BSDF at one hit (enum dispatch: no allocation, no virtual call per ray).
#[derive(Clone, Debug, PartialEq)]
pub enum Bsdf<const N: usize> {
    /// [`lambertian`].
    Lambertian(Lambertian<N>),
    /// [`phong`].
    Phong(Phong<N, LafortuneWillems>),
    /// [`phong_notes`].
    PhongNotes(Phong<N, Notes>),
    /// [`mirror`].
    Mirror(Mirror<N>),
    /// [`dielectric`].
    Glass(Dielectric<N>),
    /// [`rough_conductor`].
    RoughConductor(RoughConductor<N>),
    /// [`rough_plastic`].
    RoughPlastic(RoughPlastic<N>),
}

/// `$body` with `$b` bound to the variant's BSDF, whichever it is.
macro_rules! dispatch {
    ($self:expr, $b:ident => $body:expr) => {
        match $self {
            Bsdf::Lambertian($b) => $body,
            Bsdf::Phong($b) => $body,
            Bsdf::PhongNotes($b) => $body,
            Bsdf::Mirror($b) => $body,
            Bsdf::Glass($b) => $body,
            Bsdf::RoughConductor($b) => $body,
            Bsdf::RoughPlastic($b) => $body,
        }
    };
}

impl<const N: usize> Bsdf<N> {
    /// The BSDF for ω_o arriving from inside the object (against the geometric normal): a
    /// dielectric's relative index inverts; the other materials are two-sided.
    pub fn seen_from_inside(&mut self) {
        if let Bsdf::Glass(g) = self {
            g.seen_from_inside();
        }
    }

    /// Scatters for carried wavelength `j` only, once the path has dropped the others (a
    /// [`Flags::WAVELENGTH_DEPENDENT`] BSDF places its direction for that wavelength).
    pub fn carry_only(&mut self, j: usize) {
        if let Bsdf::Glass(g) = self {
            g.carry_only(j);
        }
    }

    /// The BSDF for a quantity that is not radiance (light's energy, as an albedo counts
    /// it): a dielectric's transmission loses its 1/η².
    pub fn for_energy(self) -> Self {
        match self {
            Bsdf::Glass(g) => Bsdf::Glass(g.with_transport(Transport::Importance)),
            other => other,
        }
    }
}

impl<const N: usize> BxDF<N> for Bsdf<N> {
    fn flags(&self) -> Flags {
        dispatch!(self, b => b.flags())
    }

    fn f(&self, wo: DVec3, wi: DVec3) -> SpectralValue<'_, N> {
        dispatch!(self, b => b.f(wo, wi))
    }

    fn sample_f(&self, wo: DVec3, u: [f64; 2]) -> Option<BsdfSample<'_, N>> {
        dispatch!(self, b => b.sample_f(wo, u))
    }

    fn pdf(&self, wo: DVec3, wi: DVec3) -> f64 {
        dispatch!(self, b => b.pdf(wo, wi))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::spectrum::Outside;

    fn flat(v: f64) -> Spectrum {
        Spectrum::new(vec![400.0, 700.0], vec![v, v], Outside::Hold).unwrap()
    }

    fn phong(d: Spectrum, s: Spectrum, exponent: f64) -> Material {
        Material::Phong(PhongParams { diffuse: d, specular: s, exponent })
    }

    /// One material of every kind, with the lobes each can have (Phong below and above the
    /// mirror cap, both glasses, both microfacet distributions).
    pub(crate) fn one_of_each() -> Vec<Material> {
        use self::ior::{Dispersion, Preset, SellmeierSpec};
        use self::microfacet::Distribution::{Beckmann, Ggx};
        let rough = |distribution| RoughConductorParams { distribution, roughness: 0.3, n: flat(0.2), k: flat(3.0) };
        vec![
            Material::lambertian(flat(0.5)),
            phong(flat(0.3), flat(0.6), 50.0),
            phong(flat(0.3), flat(0.6), 2e7),
            Material::PhongNotes(PhongParams { diffuse: flat(0.0), specular: flat(0.8), exponent: 10.0 }),
            Material::Mirror(MirrorParams::Reflectance(flat(0.9))),
            Material::Mirror(MirrorParams::Conductor { n: flat(0.2), k: flat(3.0) }),
            Material::Glass { ior: Ior::Constant(1.5) },
            Material::Glass { ior: Ior::Dispersive(Dispersion::Sellmeier(SellmeierSpec::Preset(Preset::Bk7))) },
            Material::RoughConductor(rough(Ggx)),
            Material::RoughConductor(rough(Beckmann)),
            Material::RoughPlastic(RoughPlasticParams { distribution: Ggx, roughness: 0.2, ior: 1.5, diffuse: flat(0.5) }),
        ]
    }

    /// What the scene analysis is told a material may do covers what its BSDF does, at
    /// every kind of material: a flag missing from `possible_flags` would let the
    /// integrator skip a branch the material needs (e.g. the dispersive glass's wavelength
    /// collapse).
    #[test]
    fn possible_flags_cover_every_bsdfs_flags() {
        use crate::render::spectral::Representation;
        use crate::spectrum::BoxBins;
        let setup = SpectralSetup::<4, 1>::new(Representation::Bins(BoxBins::new(400.0, 700.0, 4).unwrap()), [flat(1.0)]);
        for m in one_of_each() {
            let (bsdf, possible) = (m.prepare(&setup).bsdf(&setup, &PathLambdas::Bins).flags(), m.possible_flags());
            assert_eq!(possible | bsdf, possible, "{}: its BSDF has {bsdf:?}, the analysis is told {possible:?}", m.model());
        }
    }

    /// Energy and ranges are enforced, with the wavelength and value in the message; the
    /// sum's peak is found between the two tables' samples.
    #[test]
    fn checks_refuse_energy_creating_or_out_of_range_materials() {
        assert!(phong(flat(0.3), flat(0.7), 100.0).check().is_ok());
        let e = phong(flat(0.5), flat(0.6), 100.0).check().unwrap_err();
        assert!(matches!(e, MaterialError::Energy { .. }) && e.to_string().contains("1.1"), "{e}");
        let ramp = Spectrum::new(vec![500.0, 600.0], vec![0.2, 0.9], Outside::Zero).unwrap();
        assert!(matches!(phong(flat(0.2), ramp, 1.0).check(), Err(MaterialError::Energy { nm: 600.0, .. })));
        for n in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(phong(flat(0.1), flat(0.1), n).check(), Err(MaterialError::Exponent(_))));
        }
        assert!(Material::lambertian(flat(80.0)).check().unwrap_err().to_string().contains("percent"));
        let metal = |n: f64, k: f64| Material::Mirror(MirrorParams::Conductor { n: flat(n), k: flat(k) });
        assert!(metal(0.2, 3.0).check().is_ok());
        assert!(matches!(metal(0.0, 3.0).check(), Err(MaterialError::Index { what: "n", .. })));
        assert!(matches!(metal(0.2, -1.0).check(), Err(MaterialError::Index { what: "k", .. })));
    }
}
