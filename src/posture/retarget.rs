//! Retargeting (paper section IV.C, eq. 7): L* = sum_m w_m A_m KL*_m, from hand-drawn keys KL*_m or from a single
//! flat drawing of the new leaf.

use glam::DVec2;
use nalgebra::{DMatrix, DVector};

use super::PostureError;
use super::canonical::canonical;
use super::fit::{FramePosture, PostureFit, blend};
use crate::example::Parts;

/// Thin-plate-spline smoothing: a tiny ridge so coincident control points do not make the system singular, far
/// below any visible difference (leaf length 1).
const TPS_RIDGE: f64 = 1e-9;

/// The new leaf's key postures KL*_m, in the canonical leaf frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Retarget {
    /// KL*_m, one per example key, all with the same point count (which may differ from the example's).
    pub keys: Vec<Vec<DVec2>>,
}

impl Retarget {
    /// From hand-drawn key postures, one per example key, each drawn anywhere and at any size with the midrib in
    /// `parts`: only the correspondence between the drawings matters.
    pub fn from_keys(drawings: &[Vec<DVec2>], parts: &Parts, fit: &PostureFit) -> Result<Self, PostureError> {
        if drawings.len() != fit.keys.len() {
            return Err(PostureError::KeyCount {
                drawn: drawings.len(),
                keys: fit.keys.len(),
            });
        }
        let n = drawings[0].len();
        if let Some(k) = drawings.iter().position(|d| d.len() != n) {
            return Err(PostureError::KeyPointCount {
                key: k,
                got: drawings[k].len(),
                expected: n,
            });
        }
        Ok(Self {
            keys: drawings.iter().map(|d| canonical(d, parts)).collect(),
        })
    }

    /// From one flat drawing of the new leaf: each KL*_m is the drawing carried through the example's own
    /// deformation from its rest shape to KL_m, a thin-plate spline in the canonical frame fitted on the example's
    /// N point correspondences. Extra points of the drawing (veins, serrations) follow the same warp.
    pub fn from_drawing(
        drawing: &[DVec2],
        drawing_parts: &Parts,
        rest: &[DVec2],
        rest_parts: &Parts,
        fit: &PostureFit,
    ) -> Self {
        let source = canonical(rest, rest_parts);
        let new_leaf = canonical(drawing, drawing_parts);
        let keys = fit
            .key_shapes
            .iter()
            .map(|key| ThinPlate::fit(&source, key).apply_all(&new_leaf))
            .collect();
        Self { keys }
    }

    /// L*(t) of eq. (7) for one frame's parameters, relative to the leaf's origin O(t).
    pub fn pose(&self, frame: &FramePosture) -> Vec<DVec2> {
        blend(&frame.weights, &frame.affines, &self.keys)
    }
}

/// A 2D thin-plate spline (Bookstein 1989): f(p) = a + B p + sum_i c_i U(|p - s_i|), U(r) = r^2 ln r.
#[derive(Debug, Clone)]
pub struct ThinPlate {
    sources: Vec<DVec2>,
    coef: DMatrix<f64>,
}

fn kernel(r2: f64) -> f64 {
    if r2 <= 1e-300 { 0.0 } else { 0.5 * r2 * r2.ln() }
}

impl ThinPlate {
    /// The spline through `sources[i] -> targets[i]`.
    pub fn fit(sources: &[DVec2], targets: &[DVec2]) -> Self {
        let n = sources.len();
        let mut a = DMatrix::zeros(n + 3, n + 3);
        let mut b = DMatrix::zeros(n + 3, 2);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = kernel(sources[i].distance_squared(sources[j]));
            }
            a[(i, i)] += TPS_RIDGE;
            let row = [1.0, sources[i].x, sources[i].y];
            for (k, v) in row.iter().enumerate() {
                a[(i, n + k)] = *v;
                a[(n + k, i)] = *v;
            }
            b[(i, 0)] = targets[i].x;
            b[(i, 1)] = targets[i].y;
        }
        let coef = a
            .clone()
            .lu()
            .solve(&b)
            .or_else(|| a.pseudo_inverse(1e-12).ok().map(|p| p * &b))
            .unwrap_or_else(|| DMatrix::zeros(n + 3, 2));
        Self {
            sources: sources.to_vec(),
            coef,
        }
    }

    /// f(p).
    pub fn apply(&self, p: DVec2) -> DVec2 {
        let n = self.sources.len();
        let mut basis = DVector::zeros(n + 3);
        for (i, s) in self.sources.iter().enumerate() {
            basis[i] = kernel(p.distance_squared(*s));
        }
        basis[n] = 1.0;
        basis[n + 1] = p.x;
        basis[n + 2] = p.y;
        let out = self.coef.transpose() * basis;
        DVec2::new(out[0], out[1])
    }

    /// f at every point.
    pub fn apply_all(&self, points: &[DVec2]) -> Vec<DVec2> {
        points.iter().map(|p| self.apply(*p)).collect()
    }
}
