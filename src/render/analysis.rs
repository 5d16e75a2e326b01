//! What a scene uses, found once before any path is traced, so that the integrator is built
//! for that scene and a scene pays only for the models it uses (issue 16, item 3).
//!
//! The analysis reads the built [`Scene`]: the materials some shape uses (a material that is
//! declared but on no shape is dropped when the scene is built, so it is neither prepared
//! nor dispatched on; the analysis names it), the flags each may have
//! ([`Material::possible_flags`]), and the lights. From it:
//!
//! - **dispersion**: only a scene with a wavelength-dependent material gets the integrator
//!   that tests for it and collapses a path to one wavelength
//!   ([`super::integrator::PathTracer::radiance`] is compiled twice, with and without);
//! - **next-event estimation** happens only at a vertex whose material has a lobe that can be
//!   evaluated (diffuse or glossy), and only when there is a light: a scene of mirrors and
//!   glass, or one without lights, casts no shadow rays (the analysis says so up front);
//! - delta lobes, transmission and IES lookups cost nothing where no material or light has
//!   them, since they live inside the material and light variants that are never reached.
//!
//! The analysis is logged and goes into the render record and the report.

use serde::Serialize;

use super::lights::Light;
use super::materials::{Flags, Material};

/// What a scene uses.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Analysis {
    /// The material models some shape uses and how many materials of each
    /// (`"3 lambertian, 1 dispersive glass"`; `"none"`).
    pub materials: String,
    /// Materials declared but used by no shape: dropped, never prepared.
    pub unused_materials: Vec<String>,
    /// The light models and how many of each (`"2 area, 1 ies"`; `"none"`).
    pub lights: String,
    /// Some material's sampled direction depends on wavelength (dispersive glass): paths
    /// that meet it keep one wavelength.
    pub dispersive: bool,
    /// Some material has a delta lobe (mirror, glass, a Phong above the mirror cap).
    pub delta_lobes: bool,
    /// Some material transmits (glass).
    pub transmission: bool,
    /// Next-event estimation is done: there are lights, and some material has a lobe NEE
    /// can evaluate.
    pub next_event: bool,
}

impl Analysis {
    /// The analysis of the materials `used` (each used by some shape), the materials
    /// `unused` (names of those used by none) and the lights.
    pub fn of(used: &[Material], unused: Vec<String>, lights: &[Light]) -> Analysis {
        let any = |flag: Flags| used.iter().any(|m| m.possible_flags().contains(flag));
        Analysis {
            materials: census(used.iter().map(Material::model)),
            unused_materials: unused,
            lights: census(lights.iter().map(Light::model)),
            dispersive: any(Flags::WAVELENGTH_DEPENDENT),
            delta_lobes: any(Flags::SPECULAR),
            transmission: any(Flags::TRANSMISSION),
            next_event: !lights.is_empty() && used.iter().any(|m| m.possible_flags().has_non_delta()),
        }
    }

    /// One line for the log and the report: `materials 3 lambertian; lights 1 area;
    /// next-event estimation; no dispersion, delta lobes or transmission; unused: glass`.
    pub fn summary(&self) -> String {
        let mut has = Vec::new();
        let mut lacks = Vec::new();
        for (on, what) in [(self.dispersive, "dispersion"), (self.delta_lobes, "delta lobes"), (self.transmission, "transmission")] {
            if on { has.push(what) } else { lacks.push(what) }
        }
        let mut parts = vec![
            format!("materials {}", self.materials),
            format!("lights {}", self.lights),
            if self.next_event { "next-event estimation".into() } else { "no next-event estimation".into() },
        ];
        if !has.is_empty() {
            parts.push(has.join(", "));
        }
        if !lacks.is_empty() {
            parts.push(format!("no {}", or_list(&lacks)));
        }
        if !self.unused_materials.is_empty() {
            parts.push(format!("unused (dropped): {}", self.unused_materials.join(", ")));
        }
        parts.join("; ")
    }
}

/// `"a, b or c"`.
fn or_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// `"2 area, 1 spot"`: each distinct name with its count, in order of first appearance;
/// `"none"` for no names.
pub fn census<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for name in names {
        match counts.iter_mut().find(|(m, _)| *m == name) {
            Some((_, n)) => *n += 1,
            None => counts.push((name, 1)),
        }
    }
    if counts.is_empty() {
        return "none".into();
    }
    counts.iter().map(|(m, n)| format!("{n} {m}")).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::render::lights::point::PointLight;
    use crate::render::materials::tests::one_of_each;
    use crate::spectrum::{Outside, Spectrum};

    fn flat(v: f64) -> Spectrum {
        Spectrum::new(vec![400.0, 700.0], vec![v, v], Outside::Hold).unwrap()
    }

    fn point() -> Light {
        Light::Point(PointLight { position: DVec3::ZERO, intensity: flat(1.0) })
    }

    /// A diffuse scene needs NEE and nothing else; glass brings transmission, delta lobes
    /// and (when dispersive) dispersion; a scene of delta lobes alone, or without lights,
    /// does no NEE.
    #[test]
    fn finds_what_each_scene_uses() {
        let all = one_of_each();
        let diffuse = Analysis::of(&all[..1], vec!["glass".into()], &[point()]);
        assert_eq!(
            (diffuse.next_event, diffuse.dispersive, diffuse.delta_lobes, diffuse.transmission),
            (true, false, false, false)
        );
        assert_eq!(
            diffuse.summary(),
            "materials 1 lambertian; lights 1 point; next-event estimation; no dispersion, delta lobes or transmission; unused (dropped): glass"
        );
        let glass: Vec<Material> = all.iter().filter(|m| m.model().contains("glass")).cloned().collect();
        let a = Analysis::of(&glass, vec![], &[point()]);
        assert_eq!((a.next_event, a.dispersive, a.delta_lobes, a.transmission), (false, true, true, true), "{}", a.summary());
        assert_eq!(a.materials, "1 glass, 1 dispersive glass");
        let dark = Analysis::of(&all, vec![], &[]);
        assert!(!dark.next_event && dark.dispersive, "{}", dark.summary());
        assert_eq!(dark.lights, "none");
    }
}
