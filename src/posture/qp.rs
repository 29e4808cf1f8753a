//! Least squares on the probability simplex: min ||G w - b||^2 subject to w >= 0 and sum w = 1, the weight problem
//! of eq. (4) with its constraints (weights non-negative, summing to 1: a pose is a convex blend of keys).
//!
//! A primal active-set method (Nocedal & Wright, "Numerical Optimization", 2nd ed., algorithm 16.3) on the normal
//! equations H = G^T G, f = G^T b. For the handful of key postures a leaf has it is exact and takes a few
//! microseconds; `tests/posture.rs` checks it against the Clarabel interior-point solver.

use nalgebra::{DMatrix, DVector};

/// Relative ridge added to H so a singular H (keys that coincide after their affines) still has one answer.
const RIDGE: f64 = 1e-12;
/// Multipliers above -TOL count as non-negative at the optimum.
const TOL: f64 = 1e-12;

/// Solves min 0.5 w^T H w - f^T w over the simplex. `H` must be symmetric positive semi-definite.
pub fn simplex_qp(h: &DMatrix<f64>, f: &DVector<f64>) -> DVector<f64> {
    simplex_qp_from(h, f, None)
}

/// [`simplex_qp`] started from a feasible guess (its zeros as the initial active set): a nearby problem's answer
/// usually finishes in one or two steps.
pub fn simplex_qp_from(h: &DMatrix<f64>, f: &DVector<f64>, start: Option<&[f64]>) -> DVector<f64> {
    let m = f.len();
    if m == 1 {
        return DVector::from_element(1, 1.0);
    }
    let scale = (0..m).map(|i| h[(i, i)]).sum::<f64>().max(1e-300) / m as f64;
    let mut h = h.clone();
    for i in 0..m {
        h[(i, i)] += RIDGE * scale;
    }
    // Start at the best vertex: feasible, and usually close.
    let best = (0..m)
        .map(|i| 0.5 * h[(i, i)] - f[i])
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |b| b.0);
    let feasible = start.filter(|s| {
        s.len() == m && s.iter().all(|x| *x >= 0.0 && x.is_finite()) && (s.iter().sum::<f64>() - 1.0).abs() < 1e-9
    });
    let (mut w, mut fixed, mut at_subspace_min) = match feasible {
        Some(s) => (
            DVector::from_column_slice(s),
            s.iter().map(|x| *x == 0.0).collect::<Vec<bool>>(),
            false,
        ),
        None => {
            let mut w = DVector::zeros(m);
            w[best] = 1.0;
            // A vertex minimizes over its one free weight. (After a full, unblocked step, likewise: then the
            // multipliers are checked directly. Testing the next step for zero instead never ends on an
            // ill-conditioned H, where the solve leaves rounding-sized steps.)
            (w, (0..m).map(|i| i != best).collect(), true)
        }
    };
    for _ in 0..(10 * m + 20) {
        let g = &h * &w - f;
        let free: Vec<usize> = (0..m).filter(|&i| !fixed[i]).collect();
        if at_subspace_min {
            // On the free set g_i + nu = 0; average for the rounding.
            let nu = -free.iter().map(|&i| g[i]).sum::<f64>() / free.len().max(1) as f64;
            // Multipliers of the active bounds: lambda_i = g_i + nu.
            let worst = (0..m)
                .filter(|&i| fixed[i])
                .map(|i| (i, g[i] + nu))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match worst {
                Some((i, lambda)) if lambda < -TOL * scale.max(1.0) => {
                    fixed[i] = false;
                    at_subspace_min = false;
                    continue;
                }
                _ => break,
            }
        }
        let k = free.len();
        // KKT system of the equality-constrained step: [H_FF 1; 1^T 0] [p; nu] = [-g_F; 0].
        let mut kkt = DMatrix::zeros(k + 1, k + 1);
        let mut rhs = DVector::zeros(k + 1);
        for (a, &i) in free.iter().enumerate() {
            for (b, &j) in free.iter().enumerate() {
                kkt[(a, b)] = h[(i, j)];
            }
            kkt[(a, k)] = 1.0;
            kkt[(k, a)] = 1.0;
            rhs[a] = -g[i];
        }
        let sol = kkt.clone().lu().solve(&rhs).unwrap_or_else(|| {
            kkt.pseudo_inverse(1e-14)
                .map(|p| p * &rhs)
                .unwrap_or_else(|_| DVector::zeros(k + 1))
        });
        let p: Vec<f64> = sol.iter().take(k).copied().collect();
        // Longest step along p that keeps every free weight non-negative.
        let mut alpha = 1.0;
        let mut blocking = None;
        for (a, &i) in free.iter().enumerate() {
            if p[a] < 0.0 {
                let r = -w[i] / p[a];
                if r < alpha {
                    alpha = r;
                    blocking = Some(i);
                }
            }
        }
        for (a, &i) in free.iter().enumerate() {
            w[i] += alpha * p[a];
        }
        match blocking {
            Some(i) => {
                w[i] = 0.0;
                fixed[i] = true;
            }
            None => at_subspace_min = true,
        }
    }
    // Clean rounding: exact zeros stay zero, and the sum is 1 to the last bit we can get.
    for x in w.iter_mut() {
        if *x < 0.0 {
            *x = 0.0;
        }
    }
    let s = w.sum();
    w / s
}
