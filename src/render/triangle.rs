//! Triangles: pbrt-v4's watertight ray–triangle test (Woop, Benthin & Wald 2013, "Watertight
//! ray/triangle intersection"; pbrt-v4 §6.5.3) and uniform area sampling.

use glam::DVec3;

use super::ray::{ErrorPoint, Ray, difference_of_products, gamma};

/// A triangle with vertices p0, p1, p2. Its front side is the one `(p1−p0)×(p2−p0)` points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// The vertices, counter-clockwise seen from the front.
    pub p: [DVec3; 3],
    /// The unit front normal, kept since every hit and every light sample on the triangle
    /// needs it (NaN for a degenerate triangle, which nothing hits or samples).
    n: DVec3,
}

/// Where a ray meets a triangle: barycentrics (b0, b1, b2) of p0, p1, p2 and the ray
/// parameter t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Barycentric weights, summing to 1.
    pub b: [f64; 3],
    /// The ray parameter of the hit.
    pub t: f64,
}

/// A ray translated to the origin, permuted so its largest axis is z and sheared to point
/// along +z (Woop et al. 2013): the per-ray half of the watertight test.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    o: DVec3,
    /// The axis of the ray's largest direction component, which becomes z; x and y follow
    /// it cyclically, so the permutation is one of three rotations.
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
    t_max: f64,
}

impl ShearedRay {
    /// The transform of `ray`.
    pub fn new(ray: &Ray) -> ShearedRay {
        let kz = ray.d.abs().max_position();
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let d = DVec3::new(ray.d[kx], ray.d[ky], ray.d[kz]);
        let sz = 1.0 / d.z;
        ShearedRay { o: ray.o, kz, sx: -d.x * sz, sy: -d.y * sz, sz, t_max: ray.t_max }
    }

    /// The same ray with another far end.
    pub fn with_t_max(self, t_max: f64) -> ShearedRay {
        ShearedRay { t_max, ..self }
    }

    /// A vertex in the ray's frame (z not yet scaled by 1/d_z).
    #[inline]
    fn shear(&self, p: DVec3) -> DVec3 {
        let q = p - self.o;
        // A match rather than indexing by kz: the branch is the same for every triangle a
        // ray meets, so it predicts perfectly, and the components stay in registers.
        let q = match self.kz {
            0 => DVec3::new(q.y, q.z, q.x),
            1 => DVec3::new(q.z, q.x, q.y),
            _ => q,
        };
        DVec3::new(q.x + self.sx * q.z, q.y + self.sy * q.z, q.z)
    }
}

/// a·b − c·d with its exact sign: the plain products when the result is certainly larger than
/// their rounding error (|e| > 4ε(|ab| + |cd|)), otherwise the compensated form.
#[inline]
fn edge(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let (ab, cd) = (a * b, c * d);
    let e = ab - cd;
    if e.abs() > 4.0 * super::ray::EPS * (ab.abs() + cd.abs()) { e } else { difference_of_products(a, b, c, d) }
}

impl Triangle {
    /// The triangle with vertices `p`.
    pub fn new(p: [DVec3; 3]) -> Triangle {
        Triangle { p, n: (p[1] - p[0]).cross(p[2] - p[0]).normalize() }
    }

    /// |(p1−p0)×(p2−p0)| / 2.
    pub fn area(&self) -> f64 {
        0.5 * (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0]).length()
    }

    /// The unit normal of the front side.
    pub fn normal(&self) -> DVec3 {
        self.n
    }

    /// The point with barycentrics `b` and its error bound, γ₇ Σ|bᵢ pᵢ| (pbrt-v4 eq. 6.30).
    pub fn point(&self, b: [f64; 3]) -> ErrorPoint {
        let terms = [self.p[0] * b[0], self.p[1] * b[1], self.p[2] * b[2]];
        let p = terms[0] + terms[1] + terms[2];
        let error = (terms[0].abs() + terms[1].abs() + terms[2].abs()) * gamma(7);
        ErrorPoint { p, error }
    }

    /// The first hit with 0 < t < `ray.t_max`, or `None`. Rays through a shared edge or
    /// vertex hit at least one of the triangles sharing it: the edge functions are computed
    /// with the exact sign, identically for both triangles.
    pub fn intersect(&self, ray: &Ray) -> Option<TriangleHit> {
        self.intersect_sheared(&ShearedRay::new(ray))
    }

    /// [`Triangle::intersect`] with the per-ray part of the transform done once.
    pub fn intersect_sheared(&self, r: &ShearedRay) -> Option<TriangleHit> {
        let [p0, p1, p2] = self.p;
        let (mut p0t, mut p1t, mut p2t) = (r.shear(p0), r.shear(p1), r.shear(p2));
        // Edge functions: twice the signed areas of the sub-triangles opposite each vertex.
        let e0 = edge(p1t.x, p2t.y, p1t.y, p2t.x);
        let e1 = edge(p2t.x, p0t.y, p2t.y, p0t.x);
        let e2 = edge(p0t.x, p1t.y, p0t.y, p1t.x);
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        p0t.z *= r.sz;
        p1t.z *= r.sz;
        p2t.z *= r.sz;
        let t_scaled = e0 * p0t.z + e1 * p1t.z + e2 * p2t.z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < r.t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > r.t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        // t must be conservatively positive (pbrt-v4 §6.8.7).
        let max_zt = p0t.z.abs().max(p1t.z.abs()).max(p2t.z.abs());
        let max_xt = p0t.x.abs().max(p1t.x.abs()).max(p2t.x.abs());
        let max_yt = p0t.y.abs().max(p1t.y.abs()).max(p2t.y.abs());
        let delta_z = gamma(3) * max_zt;
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        Some(TriangleHit { b: [e0 * inv_det, e1 * inv_det, e2 * inv_det], t })
    }

    /// A point distributed uniformly over the area (pdf 1/A), from u ∈ [0,1)² with pbrt-v4's
    /// area-preserving map (`SampleUniformTriangle`, after Heitz 2019).
    pub fn sample(&self, u: [f64; 2]) -> ErrorPoint {
        let (b0, b1) = if u[0] < u[1] {
            let b0 = u[0] / 2.0;
            (b0, u[1] - b0)
        } else {
            let b1 = u[1] / 2.0;
            (u[0] - b1, b1)
        };
        self.point([b0, b1, 1.0 - b0 - b1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Triangle {
        Triangle::new([DVec3::ZERO, DVec3::X, DVec3::Y])
    }

    #[test]
    fn hits_inside_misses_outside_and_reports_barycentrics() {
        let r = Ray::new(DVec3::new(0.25, 0.25, 1.0), -DVec3::Z);
        let h = tri().intersect(&r).unwrap();
        assert!((h.t - 1.0).abs() < 1e-15);
        assert!((h.b[0] - 0.5).abs() < 1e-15 && (h.b[1] - 0.25).abs() < 1e-15);
        assert!(tri().intersect(&Ray::new(DVec3::new(0.75, 0.75, 1.0), -DVec3::Z)).is_none());
        // Behind the origin, beyond t_max, and from the back side.
        assert!(tri().intersect(&Ray::new(DVec3::new(0.25, 0.25, 1.0), DVec3::Z)).is_none());
        assert!(tri().intersect(&Ray { t_max: 0.5, ..r }).is_none());
        assert!(tri().intersect(&Ray::new(DVec3::new(0.25, 0.25, -1.0), DVec3::Z)).is_some());
    }

    #[test]
    fn degenerate_triangles_are_never_hit() {
        let t = Triangle::new([DVec3::ZERO, DVec3::X, DVec3::X * 2.0]);
        assert!(t.intersect(&Ray::new(DVec3::new(0.5, 0.0, 1.0), -DVec3::Z)).is_none());
    }

    #[test]
    fn sampled_points_lie_on_the_triangle() {
        for i in 0..100 {
            let u = [(i as f64 * 0.618034) % 1.0, (i as f64 * 0.414214) % 1.0];
            let p = tri().sample(u).p;
            assert!(p.x >= 0.0 && p.y >= 0.0 && p.x + p.y <= 1.0 + 1e-15 && p.z == 0.0);
        }
    }
}
