//! Convex quadratic programs through the Clarabel interior-point solver (Goulart & Chen
//! 2024, "Clarabel: An interior-point solver for conic programs with quadratic objectives"):
//! the non-negative, regularised least-squares fits of the sensitivities and the monotone
//! response polynomials are both of this form.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

/// Solves  min ½ xᵀ P x + qᵀ x  subject to  C x ≥ 0  (elementwise) and  E x = e.
/// P must be symmetric positive semi-definite; only its upper triangle is passed on.
pub fn solve(p: &DMatrix<f64>, q: &DVector<f64>, c: &DMatrix<f64>, eq: Option<(&DMatrix<f64>, &DVector<f64>)>) -> anyhow::Result<DVector<f64>> {
    let n = q.len();
    let upper = CscMatrix::from(dense_rows(p).iter().map(|r| r.as_slice())).to_triu();
    // Clarabel's constraints are A x + s = b with s in a cone: C x ≥ 0 is A = −C, b = 0, s ∈ ℝ₊;
    // E x = e is A = E, b = e, s in the zero cone. Equalities come first.
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    let mut cones = Vec::new();
    if let Some((e, rhs)) = eq {
        rows.extend(dense_rows(e));
        b.extend(rhs.iter());
        cones.push(SupportedConeT::ZeroConeT(e.nrows()));
    }
    rows.extend(dense_rows(&(-c)));
    b.extend(std::iter::repeat_n(0.0, c.nrows()));
    cones.push(SupportedConeT::NonnegativeConeT(c.nrows()));
    let a = CscMatrix::from(rows.iter().map(|r| r.as_slice()));
    let settings = DefaultSettingsBuilder::default().verbose(false).build().map_err(|e| anyhow::anyhow!("clarabel settings: {e}"))?;
    let mut solver = DefaultSolver::new(&upper, q.as_slice(), &a, &b, &cones, settings).map_err(|e| anyhow::anyhow!("clarabel rejected the problem ({n} unknowns): {e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => anyhow::bail!("the quadratic program ({n} unknowns) did not solve: clarabel reports {status:?}"),
    }
    let x = DVector::from_vec(solver.solution.x.clone());
    anyhow::ensure!(x.iter().all(|v| v.is_finite()), "the quadratic program returned a non-finite solution");
    Ok(x)
}

fn dense_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_negative_least_squares_matches_the_known_active_set() {
        // min ‖A x − y‖², x ≥ 0, with A = I and y = (1, −2, 3): the answer clips to (1, 0, 3).
        let a = DMatrix::<f64>::identity(3, 3);
        let y = DVector::from_vec(vec![1.0, -2.0, 3.0]);
        let p = 2.0 * a.transpose() * &a;
        let q = -2.0 * a.transpose() * y;
        let x = solve(&p, &q, &DMatrix::identity(3, 3), None).unwrap();
        for (got, want) in x.iter().zip([1.0, 0.0, 3.0]) {
            assert!((got - want).abs() < 1e-6, "{x}");
        }
    }

    #[test]
    fn equality_constraint_is_honoured() {
        // min x₁² + x₂², x₁ + x₂ = 1, x ≥ 0  →  (½, ½).
        let p = 2.0 * DMatrix::<f64>::identity(2, 2);
        let q = DVector::zeros(2);
        let e = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let x = solve(&p, &q, &DMatrix::identity(2, 2), Some((&e, &DVector::from_element(1, 1.0)))).unwrap();
        assert!((x[0] - 0.5).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6, "{x}");
    }

    #[test]
    fn infeasible_problem_is_an_error() {
        // x ≥ 0 and x = −1 cannot both hold.
        let p = DMatrix::<f64>::identity(1, 1);
        let e = DMatrix::from_element(1, 1, 1.0);
        let err = solve(&p, &DVector::zeros(1), &DMatrix::identity(1, 1), Some((&e, &DVector::from_element(1, -1.0)))).unwrap_err();
        assert!(err.to_string().contains("did not solve"), "{err}");
    }
}
