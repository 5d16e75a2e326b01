//! Recovering the response curve (physics notes §5.4): from the six neutral patches of one
//! photograph (Mitsunaga & Nayar 1999, "Radiometric self calibration", polynomial form), or
//! from a bracket of exposures (Debevec & Malik 1997, "Recovering high dynamic range
//! radiance maps from photographs").

use nalgebra::{DMatrix, DVector};

use super::response::ResponseCurve;

/// Points on a response curve whose linear signals are known up to one scale: code values
/// `codes` with signals k·`relative` (one group per channel when the channels share a curve).
#[derive(Clone, Debug)]
pub struct GreyGroup {
    /// Code values in [0, 1].
    pub codes: Vec<f64>,
    /// Relative linear signals (any positive scale).
    pub relative: Vec<f64>,
}

/// Fits x = Σ_{n=1}^{N} c_n v^n to one or more [`GreyGroup`]s, each with its own unknown
/// scale k_g. With Σ c_n = 1 (the largest code is the clipping signal) the problem is linear
/// in (c, k):
///
/// ```text
/// min Σ_g Σ_p ((Σ_n c_n v_gp^n − k_g r_gp) / (k₀_g r_gp))²,   Σ c_n = 1,   dx/dv ≥ 0,
/// ```
///
/// a relative error (k₀ is a first guess of k, so dark greys count as much as light ones),
/// solved as a quadratic program; monotonicity is imposed at 51 code values. With six greys,
/// degree 5 is needed for S-shaped curves (a cubic leaves 5% RMS on a filmic curve of
/// contrast 0.4, degree 5 0.4%); the monotonicity bound keeps it from oscillating. Several
/// groups (channels sharing one curve) cover more of the code range: a raw-balanced blue
/// channel under tungsten light reaches only a fraction of it.
pub fn fit_polynomial(groups: &[GreyGroup], order: usize) -> anyhow::Result<ResponseCurve> {
    anyhow::ensure!((1..=5).contains(&order), "polynomial response order must be 1 … 5, got {order}");
    let points: usize = groups.iter().map(|g| g.codes.len()).sum();
    // Unknowns c_1 … c_N and one k per group, less one equality; one more point than that.
    let needed = order + groups.len();
    anyhow::ensure!(
        points >= needed && groups.iter().all(|g| g.codes.len() >= 2),
        "a degree-{order} response fit needs at least {needed} unclipped grey patches with signal (two per channel), got {points}: \
         lower `order`, fix the exposure so fewer greys clip, or give a bracket"
    );
    let n = order + groups.len();
    let mut a = DMatrix::zeros(points, n);
    let mut row = 0;
    for (g, group) in groups.iter().enumerate() {
        anyhow::ensure!(group.codes.len() == group.relative.len(), "{} code values but {} relative radiances", group.codes.len(), group.relative.len());
        for (&v, &r) in group.codes.iter().zip(&group.relative) {
            anyhow::ensure!(v.is_finite() && r.is_finite() && r > 0.0 && (0.0..=1.0).contains(&v), "grey patch code value {v} / radiance {r} out of range");
        }
        // First guess of k from a straight line through the brightest grey.
        let top = (0..group.codes.len()).max_by(|&x, &y| group.codes[x].total_cmp(&group.codes[y])).expect("non-empty");
        let k0 = group.codes[top].max(1e-6) / group.relative[top];
        for (&v, &r) in group.codes.iter().zip(&group.relative) {
            let w = 1.0 / (k0 * r);
            for j in 0..order {
                a[(row, j)] = w * v.powi(j as i32 + 1);
            }
            a[(row, order + g)] = -w * r;
            row += 1;
        }
    }
    let p = 2.0 * a.transpose() * &a;
    let q = DVector::zeros(n);
    // Monotone: Σ n c_n v^(n−1) ≥ 0 at 51 code values; every k ≥ 0.
    let mut c = DMatrix::zeros(51 + groups.len(), n);
    for i in 0..51 {
        let v = i as f64 / 50.0;
        for j in 0..order {
            c[(i, j)] = (j + 1) as f64 * v.powi(j as i32);
        }
    }
    for g in 0..groups.len() {
        c[(51 + g, order + g)] = 1.0;
    }
    let mut e = DMatrix::zeros(1, n);
    e.view_mut((0, 0), (1, order)).fill(1.0);
    let x = super::qp::solve(&p, &q, &c, Some((&e, &DVector::from_element(1, 1.0))))?;
    let curve = ResponseCurve::Polynomial { coefficients: x.iter().take(order).copied().collect() };
    curve.validate()?;
    Ok(curve)
}

/// One exposure of a bracket: code values of the same points (patches), in one channel.
#[derive(Clone, Debug)]
pub struct BracketShot {
    /// Relative exposure time Δt_j.
    pub exposure: f64,
    /// Code value of each point in [0, 1]; `None` where the point was not measured.
    pub codes: Vec<Option<f64>>,
}

/// Debevec–Malik: with Z_ij the code (quantised to `levels` bins) of point i in shot j and
/// g = ln f⁻¹, minimises
///
/// ```text
/// Σ_ij {w(Z_ij)[g(Z_ij) − ln E_i − ln Δt_j]}² + λ Σ_z [w(z) g″(z)]²,
/// ```
///
/// with the hat weight w(z) = z − Z_min below the middle and Z_max − z above (zero at 0 and at
/// clipping), g(middle) = 0, by least squares (SVD). The result is normalised to x(1) = 1.
pub fn debevec_malik(shots: &[BracketShot], levels: usize, smoothness: f64) -> anyhow::Result<ResponseCurve> {
    anyhow::ensure!(shots.len() >= 2, "a bracket needs at least 2 exposures, got {}", shots.len());
    anyhow::ensure!((16..=4096).contains(&levels), "Debevec–Malik levels must be 16 … 4096, got {levels}");
    let points = shots[0].codes.len();
    anyhow::ensure!(shots.iter().all(|s| s.codes.len() == points && s.exposure > 0.0), "every shot of a bracket needs the same points and a positive exposure");
    let zmax = (levels - 1) as f64;
    let weight = |z: usize| {
        let z = z as f64;
        if z <= 0.5 * zmax { z } else { zmax - z }
    };
    let samples: Vec<(usize, usize, usize)> = shots
        .iter()
        .enumerate()
        .flat_map(|(j, s)| s.codes.iter().enumerate().filter_map(move |(i, c)| c.map(|c| (i, j, (c.clamp(0.0, 1.0) * zmax).round() as usize))))
        .filter(|&(_, _, z)| weight(z) > 0.0)
        .collect();
    anyhow::ensure!(
        samples.len() >= points + 2,
        "the bracket has only {} unclipped, non-black samples for {points} points: add exposures or points",
        samples.len()
    );
    // Unknowns: g(0 … levels−1), then ln E_i.
    let unknowns = levels + points;
    let rows = samples.len() + 1 + (levels - 2);
    let mut a = DMatrix::zeros(rows, unknowns);
    let mut b = DVector::zeros(rows);
    for (r, &(i, j, z)) in samples.iter().enumerate() {
        let w = weight(z);
        a[(r, z)] = w;
        a[(r, levels + i)] = -w;
        b[r] = w * shots[j].exposure.ln();
    }
    let mut r = samples.len();
    a[(r, levels / 2)] = 1.0;
    r += 1;
    let lambda = smoothness.sqrt();
    for z in 1..levels - 1 {
        let w = lambda * weight(z);
        a[(r, z - 1)] = w;
        a[(r, z)] = -2.0 * w;
        a[(r, z + 1)] = w;
        r += 1;
    }
    let x = a.svd(true, true).solve(&b, 1e-12).map_err(|e| anyhow::anyhow!("Debevec–Malik least squares failed: {e}"))?;
    // x(v) = exp g, normalised at the top code; the lowest code is zero light.
    let top = x[levels - 1];
    let mut linear: Vec<f64> = (0..levels).map(|z| (x[z] - top).exp()).collect();
    linear[0] = 0.0;
    // Least squares does not enforce monotonicity; a running maximum removes small dips.
    for z in 1..levels {
        linear[z] = linear[z].max(linear[z - 1]);
    }
    anyhow::ensure!(linear.iter().all(|v| v.is_finite()), "Debevec–Malik produced a non-finite response");
    let curve = ResponseCurve::Table { linear };
    curve.validate()?;
    Ok(curve)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The six ColorChecker greys' luminance factors under A (physics notes §5.4).
    const GREYS: [f64; 6] = [0.888, 0.584, 0.358, 0.203, 0.092, 0.033];

    fn truths() -> [ResponseCurve; 3] {
        [ResponseCurve::Srgb, ResponseCurve::Gamma { gamma: 2.2 }, ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 }]
    }

    /// 8-bit code of linear signal x through `curve`.
    fn code8(curve: &ResponseCurve, x: f64) -> f64 {
        (curve.from_linear(x) * 255.0).round() / 255.0
    }

    #[test]
    fn six_greys_recover_srgb_gamma_and_s_curves_to_one_and_a_half_percent() {
        for truth in truths() {
            // White at 90% of clipping, 8-bit quantised.
            let codes: Vec<f64> = GREYS.iter().map(|g| code8(&truth, 0.9 * g / GREYS[0])).collect();
            let fit = fit_polynomial(&[GreyGroup { codes, relative: GREYS.to_vec() }], 5).unwrap();
            let rms = fit.rms_difference(&truth);
            assert!(rms < 0.015, "{truth:?}: RMS {rms:.4}");
        }
    }

    #[test]
    fn bracket_recovers_every_curve_to_half_a_percent() {
        // 24 points spread over 4.7 stops (like a chart), 9 shots ±4 EV.
        let radiance: Vec<f64> = (0..24).map(|i| 0.033 * (0.888f64 / 0.033).powf(i as f64 / 23.0)).collect();
        for truth in truths() {
            let shots: Vec<BracketShot> = (-4..=4)
                .map(|ev| {
                    let t = 2f64.powi(ev);
                    BracketShot { exposure: t, codes: radiance.iter().map(|e| Some(code8(&truth, (0.5 * e * t).min(1.0)))).collect() }
                })
                .collect();
            let fit = debevec_malik(&shots, 256, 20.0).unwrap();
            let rms = fit.rms_difference(&truth);
            assert!(rms < 0.005, "{truth:?}: RMS {rms:.4}");
        }
    }

    #[test]
    fn too_few_greys_and_short_brackets_are_errors() {
        let err = fit_polynomial(&[GreyGroup { codes: vec![0.5, 0.2], relative: vec![0.5, 0.2] }], 3).unwrap_err().to_string();
        assert!(err.contains("at least 4 unclipped grey patches"), "{err}");
        let one = BracketShot { exposure: 1.0, codes: vec![Some(0.5)] };
        assert!(debevec_malik(&[one], 256, 10.0).is_err());
    }
}
