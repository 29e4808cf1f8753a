//! Retargeting (paper section IV.C, eq. 7): L* = sum_m w_m A_m KL*_m, from hand-drawn keys KL*_m or from a single
//! flat drawing of the new leaf.

use glam::DVec2;
use nalgebra::{DMatrix, DVector};

use super::PostureError;
use super::canonical::canonical;
use super::fit::{FramePosture, PostureFit, blend};
use super::plausible::{extent, growth_bound};
use crate::example::Parts;
use crate::trajectory::ArcPath;

/// Thin-plate-spline smoothing: a tiny ridge so coincident control points do not make the system singular, far
/// below any visible difference (leaf length 1).
const TPS_RIDGE: f64 = 1e-9;
/// Bisection steps on the share of a key's bend that keeps a new leaf within its extent (2^-12 of the bend).
const BEND_BISECTIONS: usize = 12;
/// Extents within this share of a bound are within it: rounding must not decide whether a leaf is reshaped (a leaf
/// placed elsewhere would pose differently).
const BOUND_TOLERANCE: f64 = 1e-9;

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
    ///
    /// The drawing keeps its size: its coordinates are in the example's units, so at scale 1 a leaf drawn with a
    /// midrib of 0.78 example leaf lengths is posed that long (a ginkgo's short midrib under its wide fan). And it
    /// stays plausible (see [`super::plausible`]): the bend onto a key may enlarge the new leaf no more than the
    /// example's key is enlarged over its rest shape, and should a leaf still pose larger than the fit's growth
    /// bound in some frame, all its keys shrink by the excess.
    pub fn from_drawing(
        drawing: &[DVec2],
        drawing_parts: &Parts,
        rest: &[DVec2],
        rest_parts: &Parts,
        fit: &PostureFit,
    ) -> Self {
        let source = canonical(rest, rest_parts);
        let new_leaf = canonical(drawing, drawing_parts);
        let midrib = |p: &[DVec2], parts: &Parts| ArcPath::new(&p[parts.midrib.0..parts.midrib.1]).length();
        let size = midrib(drawing, drawing_parts) / midrib(rest, rest_parts).max(1e-300);
        let size = if size.is_finite() && size > 0.0 { size } else { 1.0 };
        let (source_extent, leaf_extent) = (extent(&source).max(1e-300), extent(&new_leaf));
        let mut keys: Vec<Vec<DVec2>> = fit
            .key_shapes
            .iter()
            .map(|key| {
                // The bend may not grow the leaf: a thin plate extrapolates bends past the example's outline (a
                // ginkgo's fan is wider than the library leaf), so the new key may be no larger than the larger of
                // the spline's affine part applied to it and the example key's own growth over its rest shape.
                // Where the full bend would be, it is relaxed toward the affine part, by bisection on its share.
                let plate = ThinPlate::fit(&source, key);
                let affine = extent(&plate.apply_all_bent(&new_leaf, 0.0));
                let allowed = affine.max(leaf_extent * (extent(key) / source_extent).max(1.0));
                let mut k = plate.apply_all(&new_leaf);
                if extent(&k) > allowed * (1.0 + BOUND_TOLERANCE) {
                    let (mut lo, mut hi) = (0.0, 1.0);
                    for _ in 0..BEND_BISECTIONS {
                        let mid = 0.5 * (lo + hi);
                        if extent(&plate.apply_all_bent(&new_leaf, mid)) > allowed * (1.0 + BOUND_TOLERANCE) {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    k = plate.apply_all_bent(&new_leaf, lo);
                }
                k.iter_mut().for_each(|p| *p *= size);
                k
            })
            .collect();
        // The model's guarantee: every example frame posed within the bound; poses between frames are convex blends
        // of two frames' poses, never larger than the larger.
        let drawn = leaf_extent * size * fit.leaf_length;
        let bound = growth_bound(fit.own_growth, None);
        let worst = fit
            .frames
            .iter()
            .map(|f| extent(&blend(&f.weights, &f.affines, &keys)))
            .fold(0.0, f64::max);
        if drawn > 0.0 && worst > bound * drawn * (1.0 + BOUND_TOLERANCE) {
            let s = bound * drawn / worst;
            keys.iter_mut().flatten().for_each(|p| *p *= s);
        }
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
        self.apply_bent(p, 1.0)
    }

    fn apply_bent(&self, p: DVec2, bend: f64) -> DVec2 {
        let n = self.sources.len();
        let mut basis = DVector::zeros(n + 3);
        for (i, s) in self.sources.iter().enumerate() {
            basis[i] = bend * kernel(p.distance_squared(*s));
        }
        basis[n] = 1.0;
        basis[n + 1] = p.x;
        basis[n + 2] = p.y;
        let out = self.coef.transpose() * basis;
        DVec2::new(out[0], out[1])
    }

    /// f at every point.
    pub fn apply_all(&self, points: &[DVec2]) -> Vec<DVec2> {
        self.apply_all_bent(points, 1.0)
    }

    /// The affine part a + B p plus `bend` times the non-affine part sum_i c_i U(|p - s_i|), at every point: 1 is
    /// the spline, 0 its best affine map.
    pub fn apply_all_bent(&self, points: &[DVec2], bend: f64) -> Vec<DVec2> {
        points.iter().map(|p| self.apply_bent(*p, bend)).collect()
    }
}
