//! Uneven illumination across the chart, fitted from the photograph itself. Real lighting is
//! never flat: a lamp to one side lights the chart's near edge more (issue 14 measured about
//! 10 % across a chart, and dividing it out cut the fit residual from 1.4 % to 0.1–0.4 %).
//!
//! The model is a plane in chart coordinates, E(u, v) = 1 + a (u − ½) + b (v − ½), 1 at the
//! chart's centre. Each patch is one reflectance, so inside it the linear signal is
//! x = ρ_p E(u, v) and its relative slope x / x̄_p − 1 ≈ a (u − ū_p) + b (v − v̄_p) is the
//! lighting's alone, whatever the patch's colour; a and b are the least-squares fit of that
//! over the pixels of every patch and channel, weighted by the patch mean squared (the
//! relative noise of a dark patch is large; x − x̄_p has about the same noise everywhere)
//! (a patch's own mean drops out, so neither a
//! chart's layout nor its colours are confused with the light). Each patch's mean is then
//! divided by E at its centre. A first-order field is what a patch's extent can tell: a
//! curvature would need the absolute patch levels, which are what is being measured.

/// The fitted plane E(u, v) = 1 + a (u − ½) + b (v − ½).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gradient {
    /// a: relative change of the light across the chart's width (u from 0 to 1).
    pub across: f64,
    /// b: relative change down the chart's height (v from 0 to 1).
    pub down: f64,
}

impl Gradient {
    /// E(u, v).
    pub fn at(&self, u: f64, v: f64) -> f64 {
        1.0 + self.across * (u - 0.5) + self.down * (v - 0.5)
    }

    /// The least-squares plane from every patch's pixels: `pixels[p]` are the linear values
    /// of patch `p` and `positions[p]` their chart coordinates, in the same order. Channels
    /// whose patch mean is not positive carry no slope and are skipped.
    pub fn fit(pixels: &[Vec<[f64; 3]>], positions: &[Vec<[f64; 2]>]) -> anyhow::Result<Gradient> {
        // Weighted normal equations of  r = a du + b dv  over pixels and channels.
        let (mut suu, mut suv, mut svv, mut sur, mut svr) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (px, pos) in pixels.iter().zip(positions) {
            let n = px.len() as f64;
            let (mu, mv) = (pos.iter().map(|p| p[0]).sum::<f64>() / n, pos.iter().map(|p| p[1]).sum::<f64>() / n);
            for c in 0..3 {
                let mean = px.iter().map(|x| x[c]).sum::<f64>() / n;
                if mean <= 0.0 {
                    continue;
                }
                let w = mean * mean;
                for (x, p) in px.iter().zip(pos) {
                    let (du, dv, r) = (p[0] - mu, p[1] - mv, x[c] / mean - 1.0);
                    (suu, suv, svv, sur, svr) = (suu + w * du * du, suv + w * du * dv, svv + w * dv * dv, sur + w * du * r, svr + w * dv * r);
                }
            }
        }
        let det = suu * svv - suv * suv;
        anyhow::ensure!(det > 0.0, "the illumination gradient cannot be fitted: the patches have no extent in the photo (check the corners)");
        Ok(Gradient { across: (svv * sur - suv * svr) / det, down: (suu * svr - suv * sur) / det })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planted_plane_is_recovered_whatever_the_patch_colours() {
        let truth = Gradient { across: -0.1, down: 0.04 };
        let (mut pixels, mut positions) = (Vec::new(), Vec::new());
        for p in 0..24 {
            let (cu, cv) = ((p % 6) as f64 + 0.5, (p / 6) as f64 + 0.5);
            let rho = [0.05 + 0.03 * p as f64, 0.9 - 0.03 * p as f64, 0.2];
            let (mut px, mut pos) = (Vec::new(), Vec::new());
            for i in 0..10 {
                for j in 0..10 {
                    let (u, v) = ((cu + 0.06 * (i as f64 - 4.5)) / 6.0, (cv + 0.06 * (j as f64 - 4.5)) / 4.0);
                    px.push(rho.map(|r| r * truth.at(u, v)));
                    pos.push([u, v]);
                }
            }
            pixels.push(px);
            positions.push(pos);
        }
        let fit = Gradient::fit(&pixels, &positions).unwrap();
        // Within a patch E is linear, so the relative slope is exact up to E(ū)'s own tilt.
        assert!((fit.across - truth.across).abs() < 0.006 && (fit.down - truth.down).abs() < 0.003, "{fit:?}");
        assert!(Gradient::fit(&[vec![[1.0; 3]; 4]], &[vec![[0.5, 0.5]; 4]]).is_err());
    }
}
