//! CIELAB, ΔE*ab (1976) and CIEDE2000 (CIE 142-2001; Sharma, Wu & Dalal 2005).

use serde::{Deserialize, Serialize};

use super::Xyz;

/// CIE 1976 L*a*b* coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Lab {
    /// Lightness L* (0 black, 100 the white).
    pub l: f64,
    /// a* (green − / red +).
    pub a: f64,
    /// b* (blue − / yellow +).
    pub b: f64,
}

/// f(t) of CIE 015: t^(1/3) above ε = (6/29)³, else the linear segment t/(3 (6/29)²) + 4/29.
fn lab_f(t: f64) -> f64 {
    const D: f64 = 6.0 / 29.0;
    if t > D * D * D { t.cbrt() } else { t / (3.0 * D * D) + 4.0 / 29.0 }
}

impl Lab {
    /// L*a*b* of `xyz` against the reference white `white` (same scale, e.g. both Y = 100).
    ///
    /// L* = 116 f(Y/Yn) − 16, a* = 500 (f(X/Xn) − f(Y/Yn)), b* = 200 (f(Y/Yn) − f(Z/Zn)).
    /// A white component that is not positive (a narrow-band light with Zn = 0) makes its
    /// ratio 0 rather than NaN, so the result is always finite for finite input.
    pub fn from_xyz(xyz: Xyz, white: Xyz) -> Lab {
        let ratio = |v: f64, w: f64| if w > 0.0 { v / w } else { 0.0 };
        let (fx, fy, fz) = (lab_f(ratio(xyz.x, white.x)), lab_f(ratio(xyz.y, white.y)), lab_f(ratio(xyz.z, white.z)));
        Lab { l: 116.0 * fy - 16.0, a: 500.0 * (fx - fy), b: 200.0 * (fy - fz) }
    }

    /// ΔE*ab: the Euclidean distance in L*a*b* (CIE 1976).
    pub fn delta_e76(self, o: Lab) -> f64 {
        ((self.l - o.l).powi(2) + (self.a - o.a).powi(2) + (self.b - o.b).powi(2)).sqrt()
    }

    /// ΔE00 (CIEDE2000) with k_L = k_C = k_H = 1, following Sharma, Wu & Dalal (2005),
    /// eqs. (1)–(22), including their conventions for hue when a chroma is zero.
    pub fn delta_e2000(self, o: Lab) -> f64 {
        let deg = f64::to_degrees;
        let rad = f64::to_radians;
        // (2)–(6): a' stretched by G, C', h' (degrees in [0, 360); 0 when a' = b = 0).
        let c_bar = 0.5 * (self.a.hypot(self.b) + o.a.hypot(o.b));
        let c7 = c_bar.powi(7);
        let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
        let prime = |lab: Lab| {
            let a = (1.0 + g) * lab.a;
            let c = a.hypot(lab.b);
            let h = if a == 0.0 && lab.b == 0.0 { 0.0 } else { deg(lab.b.atan2(a)).rem_euclid(360.0) };
            (c, h)
        };
        let ((c1, h1), (c2, h2)) = (prime(self), prime(o));
        // (8)–(10): ΔL', ΔC', Δh' (Δh' = 0 if a chroma is zero), ΔH'.
        let dl = o.l - self.l;
        let dc = c2 - c1;
        let dh = if c1 * c2 == 0.0 {
            0.0
        } else {
            let d = h2 - h1;
            if d > 180.0 { d - 360.0 } else if d < -180.0 { d + 360.0 } else { d }
        };
        let d_big_h = 2.0 * (c1 * c2).sqrt() * rad(dh / 2.0).sin();
        // (12)–(14): means; the mean hue goes the short way round (or is the sum if a chroma is zero).
        let l_bar = 0.5 * (self.l + o.l);
        let c_bar_p = 0.5 * (c1 + c2);
        let h_bar = if c1 * c2 == 0.0 {
            h1 + h2
        } else if (h1 - h2).abs() <= 180.0 {
            0.5 * (h1 + h2)
        } else if h1 + h2 < 360.0 {
            0.5 * (h1 + h2 + 360.0)
        } else {
            0.5 * (h1 + h2 - 360.0)
        };
        // (15)–(21): weighting functions and the rotation term.
        let t = 1.0 - 0.17 * rad(h_bar - 30.0).cos() + 0.24 * rad(2.0 * h_bar).cos() + 0.32 * rad(3.0 * h_bar + 6.0).cos()
            - 0.20 * rad(4.0 * h_bar - 63.0).cos();
        let d_theta = 30.0 * (-((h_bar - 275.0) / 25.0).powi(2)).exp();
        let cb7 = c_bar_p.powi(7);
        let r_c = 2.0 * (cb7 / (cb7 + 25f64.powi(7))).sqrt();
        let l50 = (l_bar - 50.0).powi(2);
        let s_l = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
        let s_c = 1.0 + 0.045 * c_bar_p;
        let s_h = 1.0 + 0.015 * c_bar_p * t;
        let r_t = -(rad(2.0 * d_theta)).sin() * r_c;
        // (22)
        let (tl, tc, th) = (dl / s_l, dc / s_c, d_big_h / s_h);
        (tl * tl + tc * tc + th * th + r_t * tc * th).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sharma, Wu & Dalal (2005), Table 1: (L1, a1, b1, L2, a2, b2, ΔE00), all 34 pairs.
    const SHARMA: [[f64; 7]; 34] = [
        [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
        [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
        [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
        [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
        [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
        [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
        [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
        [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
        [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
        [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
        [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
        [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
        [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
        [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
        [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
        [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
        [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
        [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
        [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
        [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
        [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
    ];

    #[test]
    fn ciede2000_matches_all_34_sharma_pairs_both_ways() {
        for (i, p) in SHARMA.iter().enumerate() {
            let (x, y) = (Lab { l: p[0], a: p[1], b: p[2] }, Lab { l: p[3], a: p[4], b: p[5] });
            for d in [x.delta_e2000(y), y.delta_e2000(x)] {
                assert!((d - p[6]).abs() < 1e-4, "pair {}: {d:.5} vs {}", i + 1, p[6]);
            }
        }
    }

    #[test]
    fn lab_of_the_white_and_of_mid_grey() {
        let w = Xyz { x: 95.047, y: 100.0, z: 108.883 };
        let lab = Lab::from_xyz(w, w);
        assert!((lab.l - 100.0).abs() < 1e-12 && lab.a.abs() < 1e-12 && lab.b.abs() < 1e-12);
        // Y = 18.42 % is L* = 50 (f = 66/116).
        let g = Lab::from_xyz(w * 0.184186, w);
        assert!((g.l - 50.0).abs() < 1e-3, "{}", g.l);
        // Below ε the linear segment: L* = κ Y/Yn with κ = 24389/27.
        let d = Lab::from_xyz(w * 1e-4, w);
        assert!((d.l - 24389.0 / 27.0 * 1e-4).abs() < 1e-9);
        assert_eq!(Lab::from_xyz(Xyz::default(), w).l, 0.0);
    }

    #[test]
    fn extremes_stay_finite() {
        let narrow = Xyz { x: 10.0, y: 100.0, z: 0.0 };
        let lab = Lab::from_xyz(Xyz { x: 1.0, y: 5.0, z: 0.0 }, narrow);
        assert!(lab.l.is_finite() && lab.a.is_finite() && lab.b.is_finite());
        let huge = Lab::from_xyz(Xyz { x: 1e300, y: 1e300, z: 1e300 }, narrow);
        assert!(huge.l.is_finite());
        let grey = Lab { l: 50.0, a: 0.0, b: 0.0 };
        assert_eq!(grey.delta_e2000(grey), 0.0);
        let far = Lab { l: 0.0, a: -128.0, b: 127.0 }.delta_e2000(Lab { l: 100.0, a: 127.0, b: -128.0 });
        assert!(far.is_finite() && far > 50.0);
    }

    #[test]
    fn delta_e76_is_euclidean() {
        let (a, b) = (Lab { l: 50.0, a: 3.0, b: 0.0 }, Lab { l: 50.0, a: 0.0, b: 4.0 });
        assert_eq!(a.delta_e76(b), 5.0);
    }
}
