//! Analytic spheres: ray intersection with a cancellation-free discriminant (pbrt-v4 §6.8.5,
//! after Haines et al. 2019, "Precision improvements for ray/sphere intersection") and
//! uniform area sampling.

use std::f64::consts::PI;

use glam::DVec3;

use super::ray::{ErrorPoint, Ray, gamma};

/// A sphere; its front side faces outwards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: DVec3,
    /// Radius, > 0.
    pub radius: f64,
}

/// Hits closer than this fraction of the sphere's scale (|centre| + radius) are taken as the
/// sphere's own surface at a ray's origin and ignored. Far above the f64 error of t.
const SELF_HIT: f64 = 1e-9;

impl Sphere {
    /// 4πr².
    pub fn area(&self) -> f64 {
        4.0 * PI * self.radius * self.radius
    }

    /// The nearest root of |o + t d − c|² = r² with 0 < t < `ray.t_max`.
    pub fn intersect(&self, ray: &Ray) -> Option<f64> {
        let oc = ray.o - self.center;
        let a = ray.d.length_squared();
        let b = 2.0 * ray.d.dot(oc);
        let c = oc.length_squared() - self.radius * self.radius;
        // b² − 4ac = 4a (r − |f|)(r + |f|), f the foot of the perpendicular from the centre.
        let f = oc - ray.d * (b / (2.0 * a));
        let len = f.length();
        let disc = 4.0 * a * (self.radius + len) * (self.radius - len);
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let q = if b < 0.0 { -0.5 * (b - root) } else { -0.5 * (b + root) };
        let (mut t0, mut t1) = (q / a, c / q);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        let t_min = SELF_HIT * (self.center.abs().max_element() + self.radius) / a.sqrt();
        [t0, t1].into_iter().find(|&t| t > t_min && t < ray.t_max)
    }

    /// The surface point nearest to `p`, with its error bound (pbrt-v4 reprojects the same way).
    pub fn project(&self, p: DVec3) -> ErrorPoint {
        let local = p - self.center;
        let local = local * (self.radius / local.length());
        let p = self.center + local;
        ErrorPoint { p, error: local.abs() * gamma(5) + p.abs() * gamma(1) }
    }

    /// The outward unit normal at surface point `p`.
    pub fn normal(&self, p: DVec3) -> DVec3 {
        (p - self.center).normalize()
    }

    /// A point distributed uniformly over the area (pdf 1/(4πr²)).
    pub fn sample(&self, u: [f64; 2]) -> ErrorPoint {
        let z = 1.0 - 2.0 * u[0];
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u[1];
        self.project(self.center + DVec3::new(r * phi.cos(), r * phi.sin(), z) * self.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_from_outside_and_inside() {
        let s = Sphere { center: DVec3::new(0.0, 0.0, 5.0), radius: 1.0 };
        let t = s.intersect(&Ray::new(DVec3::ZERO, DVec3::Z)).unwrap();
        assert!((t - 4.0).abs() < 1e-12);
        let t = s.intersect(&Ray::new(DVec3::new(0.0, 0.0, 5.0), DVec3::X * 2.0)).unwrap();
        assert!((t - 0.5).abs() < 1e-12);
        assert!(s.intersect(&Ray::new(DVec3::ZERO, DVec3::X)).is_none());
        assert!(s.intersect(&Ray::new(DVec3::ZERO, -DVec3::Z)).is_none());
    }

    #[test]
    fn tiny_sphere_far_away_keeps_precision() {
        // The naive b² − 4ac loses every digit here.
        let s = Sphere { center: DVec3::new(0.0, 0.0, 1e5), radius: 1e-3 };
        let t = s.intersect(&Ray::new(DVec3::new(0.0, 0.5e-3, 0.0), DVec3::Z)).unwrap();
        let expected = 1e5 - (1e-6f64 - 0.25e-6).sqrt();
        assert!((t - expected).abs() < 1e-9, "{t} vs {expected}");
    }

    #[test]
    fn samples_lie_on_the_surface() {
        let s = Sphere { center: DVec3::new(1.0, 2.0, 3.0), radius: 0.5 };
        for i in 0..50 {
            let p = s.sample([(i as f64 * 0.618034) % 1.0, (i as f64 * 0.414214) % 1.0]);
            assert!(((p.p - s.center).length() - 0.5).abs() < 1e-14);
        }
    }
}
