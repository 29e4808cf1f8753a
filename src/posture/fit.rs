//! Fitting posture parameters to an example clip (paper section IV.B): key postures KL_m, and per frame the
//! affines A_m and weights w_m of L(t) = sum_m w_m A_m KL_m (eq. 3).

use glam::{DAffine2, DMat2, DVec2};
use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, Matrix3x2, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

use super::PostureError;
use super::canonical::canonical;
use super::qp::simplex_qp_from;
use crate::example::ExampleClip;

/// Which model of eq. (3) to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
// Command-line values only with the `cli` feature: the core does not depend on clap otherwise.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum FitModel {
    /// The paper's: each A_m by least squares against L alone (eq. 6), then w by quadratic programming on eq. (4).
    Paper,
    /// Bregler et al. 2002: one affine shared by all keys, L = A sum_m w_m KL_m, fitted jointly. Exact when the
    /// data are of that form, and the weights it gives back are the ones that made the data.
    #[default]
    Shared,
}

/// Singular values below this share of the largest are dropped in pseudo-inverses (collinear key points).
const PINV_TOL: f64 = 1e-10;
/// Alternations of the shared fit after its closed-form start.
const SHARED_ITERATIONS: usize = 30;
/// The alternation stops once an iteration improves the squared error by less than this share.
const SHARED_TOL: f64 = 1e-3;
/// Near-equivalent solutions of the shared fit: squared errors within this share of the best (a residual within
/// 2.5% of it). Of those the fit takes the one nearest the previous frame's weights (see `KeySet::refit_from`).
pub const CONTINUITY: f64 = 0.05;
/// A frame whose weights differ from the previous frame's by more than this (L1, of at most 2: a quarter of a full
/// swap) is refined again from them.
const REFIT_JUMP: f64 = 0.5;
/// Headroom of the shared affine's stretch bound over the example's own growth (see [`stretch_cap`]).
const CAP_HEADROOM: f64 = 1.05;
/// Iterations of the projected-gradient solve of the bounded affine (FISTA on a 2 x 2 problem: microseconds).
const CAP_ITERATIONS: usize = 100;
/// The projected-gradient solve stops once a step moves the affine by less than this share of the cap.
const CAP_TOLERANCE: f64 = 1e-6;

/// Posture parameters of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramePosture {
    /// w_m: non-negative, summing to 1.
    pub weights: Vec<f64>,
    /// A_m (all equal under the shared model).
    pub affines: Vec<DAffine2>,
    /// ||L - sum w A KL|| / ||L||.
    pub residual: f64,
}

/// Key postures and per-frame parameters of a clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PostureFit {
    /// The model fitted.
    pub model: FitModel,
    /// Frames the key postures come from.
    pub keys: Vec<usize>,
    /// KL_m in the canonical leaf frame.
    pub key_shapes: Vec<Vec<DVec2>>,
    /// Parameters per frame.
    pub frames: Vec<FramePosture>,
    /// Keys whose points are (nearly) collinear, so eq. (6) needed a pseudo-inverse.
    pub rank_deficient_keys: Vec<usize>,
    /// The example's leaf length (its rest shape's midrib), the scale the affines carry.
    #[serde(default = "one")]
    pub leaf_length: f64,
    /// The example's own growth: its largest frame extent over its rest shape's ([`super::plausible::own_growth`]).
    #[serde(default = "one")]
    pub own_growth: f64,
    /// Each key's side: its margin's signed area over the rest shape's, signed so that the side the example shows
    /// most is the front (negative: the key shows the leaf's back; near zero: edge-on). A pose shows its back where
    /// sum_m w_m det(A_m) side_m is negative.
    #[serde(default)]
    pub key_sides: Vec<f64>,
    /// The side's terms per frame and key, derived from `frames` and `key_sides` on first use (see
    /// [`PostureFit::side_between`]): a fit is not edited once posed.
    #[serde(skip)]
    side_terms: Derived<SideTerms>,
}

/// Data derived from the fields beside it on first use: not compared, since it follows from them.
#[derive(Debug, Clone, Default)]
struct Derived<T>(OnceLock<T>);

impl<T> PartialEq for Derived<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// What [`PostureFit::side_between`] reads for frame k and key m (at `k * keys + m`): det(A_m(k)) s_m and the
/// mixed term of det(x A_m(k) + y A_m(k + 1)) times s_m (for the last frame, with itself).
#[derive(Debug, Clone, PartialEq, Default)]
struct SideTerms {
    keys: usize,
    terms: Vec<[f64; 2]>,
}

impl SideTerms {
    fn of(frames: &[FramePosture], key_sides: &[f64]) -> Self {
        let keys = frames.first().map_or(0, |f| f.weights.len());
        let even = frames
            .iter()
            .all(|f| f.weights.len() == keys && f.affines.len() == keys);
        if !even || keys == 0 {
            return Self::default();
        }
        let last = frames.len() - 1;
        let terms = (0..=last)
            .flat_map(|k| {
                let (a, b) = (&frames[k], &frames[(k + 1).min(last)]);
                (0..keys).map(move |m| {
                    let side = key_sides.get(m).copied().unwrap_or(1.0);
                    let (p, q) = (a.affines[m].matrix2, b.affines[m].matrix2);
                    // det(x P + y Q) = x^2 det P + y^2 det Q + x y (P00 Q11 + Q00 P11 - P10 Q01 - Q10 P01).
                    let mixed = p.x_axis.x * q.y_axis.y + q.x_axis.x * p.y_axis.y
                        - p.y_axis.x * q.x_axis.y
                        - q.y_axis.x * p.x_axis.y;
                    [p.determinant() * side, mixed * side]
                })
            })
            .collect();
        Self { keys, terms }
    }
}

fn one() -> f64 {
    1.0
}

/// How the key postures are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyChoice {
    /// These frames.
    Frames(Vec<usize>),
    /// This many, each the frame the keys before it fit worst (see [`PostureFit::fit`]).
    Count(usize),
    /// As many as the residual knee says, at most `max`.
    Auto {
        /// Upper bound on M.
        max: usize,
    },
}

/// Most keys the automatic choice uses. Ten reach the accuracy goal on every library clip with room to spare; the
/// per-pose cost grows with M, and the runtime poses up to 8 keys without allocating.
pub const MAX_KEYS: usize = 10;
/// The accuracy goal on a clip's mean residual (issue 13).
pub const RESIDUAL_GOAL: f64 = 0.05;
/// The knee accepts M keys once their mean residual is this good (half the goal), or within [`KNEE_SHARE`] of the
/// best residual any key count up to the maximum reaches.
const RESIDUAL_FINE: f64 = 0.5 * RESIDUAL_GOAL;
/// See [`RESIDUAL_FINE`]: a knee that accepted twice the best residual left three library clips above the goal.
const KNEE_SHARE: f64 = 1.25;

impl Default for KeyChoice {
    /// The automatic knee, up to [`MAX_KEYS`].
    fn default() -> Self {
        Self::Auto { max: MAX_KEYS }
    }
}

/// One frame L(t) with O(t) subtracted (the affines carry rotation and scale, so a tumbling leaf keeps tumbling).
pub fn centred_frame(clip: &ExampleClip, f: usize) -> Vec<DVec2> {
    let o = clip.origin_of(&clip.frames[f]);
    clip.frames[f].iter().map(|p| *p - o).collect()
}

/// (KL KL^T)^+ of a 3 x N homogeneous posture [x; y; 1], by SVD with a relative tolerance; also whether it was
/// rank-deficient (collinear points).
fn gram_pinv(points: &[DVec2]) -> (Matrix3<f64>, bool) {
    let mut g = Matrix3::zeros();
    for p in points {
        let h = Vector3::new(p.x, p.y, 1.0);
        g += h * h.transpose();
    }
    let svd = g.svd(true, true);
    let smax = svd.singular_values.max();
    let deficient = svd.singular_values.iter().any(|s| *s <= PINV_TOL * smax);
    (
        svd.pseudo_inverse(PINV_TOL * smax.max(1e-300))
            .unwrap_or_else(|_| Matrix3::zeros()),
        deficient,
    )
}

/// The eq. (6) projector of one key: Q = KL^T (KL KL^T)^+, one row of 3 per point, so that A = L Q.
fn projector(key: &[DVec2]) -> (Vec<[f64; 3]>, bool) {
    let (pinv, deficient) = gram_pinv(key);
    let rows = key
        .iter()
        .map(|p| {
            let q = pinv * Vector3::new(p.x, p.y, 1.0);
            [q[0], q[1], q[2]]
        })
        .collect();
    (rows, deficient)
}

/// A = L Q for a precomputed projector.
fn apply_projector(l: &[DVec2], q: &[[f64; 3]]) -> DAffine2 {
    let (mut c0, mut c1, mut c2) = (DVec2::ZERO, DVec2::ZERO, DVec2::ZERO);
    for (p, r) in l.iter().zip(q) {
        c0 += *p * r[0];
        c1 += *p * r[1];
        c2 += *p * r[2];
    }
    DAffine2 {
        matrix2: DMat2::from_cols(c0, c1),
        translation: c2,
    }
}

fn norm(points: &[DVec2]) -> f64 {
    points.iter().map(|p| p.length_squared()).sum::<f64>().sqrt()
}

/// sum_m w_m A_m KL_m: eq. (3), and eq. (7) with KL* in place of KL.
pub fn blend(weights: &[f64], affines: &[DAffine2], keys: &[Vec<DVec2>]) -> Vec<DVec2> {
    let mut out = Vec::new();
    blend_into(weights, affines, keys, &mut out);
    out
}

/// [`blend`] into `out`, reusing its allocation (keys in order, zero weights skipped: the same sums, bit for bit).
pub fn blend_into(weights: &[f64], affines: &[DAffine2], keys: &[Vec<DVec2>], out: &mut Vec<DVec2>) {
    let n = keys.first().map_or(0, |k| k.len());
    out.clear();
    out.resize(n, DVec2::ZERO);
    for ((w, a), key) in weights.iter().zip(affines).zip(keys) {
        if *w == 0.0 {
            continue;
        }
        for (o, p) in out.iter_mut().zip(key) {
            *o += a.transform_point2(*p) * *w;
        }
    }
}

/// An affine as the 2 x 3 matrix [a11 a12 a13; a21 a22 a23].
fn mat23(a: &DAffine2) -> Matrix2x3<f64> {
    let (m, t) = (a.matrix2, a.translation);
    Matrix2x3::new(m.x_axis.x, m.y_axis.x, t.x, m.x_axis.y, m.y_axis.y, t.y)
}

fn affine23(m: &Matrix2x3<f64>) -> DAffine2 {
    DAffine2 {
        matrix2: DMat2::from_cols(DVec2::new(m[(0, 0)], m[(1, 0)]), DVec2::new(m[(0, 1)], m[(1, 1)])),
        translation: DVec2::new(m[(0, 2)], m[(1, 2)]),
    }
}

/// Sum over points of the elementwise product: tr(X^T Y).
fn frobenius(x: &Matrix3<f64>, y: &Matrix3<f64>) -> f64 {
    x.component_mul(y).sum()
}

/// One frame's cross moments with the keys: X_a = sum_i kl_a,i l_i^T (3 x 2, homogeneous key points).
/// With the key moments they give every quantity the fits need without touching the points again.
struct FrameMoments {
    cross: Vec<Matrix3x2<f64>>,
}

impl FrameMoments {
    fn new(l: &[DVec2], keys: &[Vec<DVec2>]) -> Self {
        let cross = keys
            .iter()
            .map(|k| {
                let mut x = Matrix3x2::zeros();
                for (p, q) in k.iter().zip(l) {
                    let h = Vector3::new(p.x, p.y, 1.0);
                    x += h * nalgebra::RowVector2::new(q.x, q.y);
                }
                x
            })
            .collect();
        Self { cross }
    }
}

/// Key postures with everything a per-frame fit needs precomputed once per clip.
#[derive(Debug, Clone)]
pub struct KeySet {
    /// KL_m, canonical.
    pub shapes: Vec<Vec<DVec2>>,
    /// Eq. (6) projector of each key.
    projectors: Vec<Vec<[f64; 3]>>,
    /// Which keys were rank-deficient.
    deficient: Vec<bool>,
    /// Least-squares projector of the shared model's linear form: (2M+1) coefficients per point.
    shared: Vec<Vec<f64>>,
    /// Key moments M_ab = sum_i kl_a,i kl_b,i^T (homogeneous), row-major M x M.
    moments: Vec<Matrix3<f64>>,
    /// Upper bound on the shared affine's largest singular value (infinite: unbounded).
    cap: f64,
}

impl KeySet {
    /// Precomputes the projectors of canonical keys.
    pub fn new(shapes: Vec<Vec<DVec2>>) -> Self {
        let (projectors, deficient) = shapes.iter().map(|k| projector(k)).unzip();
        let m = shapes.len();
        let n = shapes[0].len();
        // Rows: x and y of every key, then ones. The projector is B^T (B B^T)^+, N x (2M+1).
        let basis = DMatrix::from_fn(2 * m + 1, n, |r, c| {
            if r == 2 * m {
                1.0
            } else {
                let p = shapes[r / 2][c];
                if r % 2 == 0 { p.x } else { p.y }
            }
        });
        let gram = &basis * basis.transpose();
        let smax = gram.norm();
        let pinv = gram
            .pseudo_inverse(PINV_TOL * smax.max(1e-300))
            .unwrap_or_else(|_| DMatrix::zeros(2 * m + 1, 2 * m + 1));
        let proj = basis.transpose() * pinv;
        let shared = (0..n).map(|i| proj.row(i).iter().copied().collect()).collect();
        let mut moments = Vec::with_capacity(m * m);
        for a in &shapes {
            for b in &shapes {
                let mut x = Matrix3::zeros();
                for (p, q) in a.iter().zip(b) {
                    x += Vector3::new(p.x, p.y, 1.0) * Vector3::new(q.x, q.y, 1.0).transpose();
                }
                moments.push(x);
            }
        }
        Self {
            shapes,
            projectors,
            deficient,
            shared,
            moments,
            cap: f64::INFINITY,
        }
    }

    /// The same keys with the shared affine's largest singular value bounded by `cap` (see [`stretch_cap`]).
    pub fn with_cap(mut self, cap: f64) -> Self {
        self.cap = cap;
        self
    }

    /// Number of keys.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True when there are no keys.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    fn moment(&self, a: usize, b: usize) -> &Matrix3<f64> {
        &self.moments[a * self.len() + b]
    }

    /// The simplex-constrained weights that best combine the keys, each under its affine, into the frame (eq. 4).
    /// The normal equations come from the moments: (A_a kl_a) . (A_b kl_b) summed over points is
    /// tr(A_a^T A_b M_ba), and (A_a kl_a) . l is tr(A_a X_a).
    fn weights(&self, affines: &[Matrix2x3<f64>], frame: &FrameMoments, start: Option<&[f64]>) -> Vec<f64> {
        let m = self.len();
        let mut h = DMatrix::zeros(m, m);
        let mut f = DVector::zeros(m);
        for a in 0..m {
            for b in a..m {
                let v = frobenius(&(affines[a].transpose() * affines[b]), &self.moment(b, a).transpose());
                h[(a, b)] = v;
                h[(b, a)] = v;
            }
            f[a] = (affines[a] * frame.cross[a]).trace();
        }
        simplex_qp_from(&h, &f, start).iter().copied().collect()
    }

    /// Moments of the blended key S = sum w_m KL_m: S S^T and S L^T.
    fn blended(&self, w: &[f64], frame: &FrameMoments) -> (Matrix3<f64>, Matrix3x2<f64>) {
        let m = self.len();
        let mut ss = Matrix3::zeros();
        let mut sl = Matrix3x2::zeros();
        for a in 0..m {
            sl += frame.cross[a] * w[a];
            for b in 0..m {
                ss += self.moment(a, b) * (w[a] * w[b]);
            }
        }
        (ss, sl)
    }

    /// The one affine that best maps the blended key sum w_m KL_m onto the frame: eq. (6), A = L S^T (S S^T)^+,
    /// with its linear part's largest singular value held to the cap (see [`bounded_affine`]).
    /// `warm`, a nearby bounded affine (the alternation's previous one), starts the bounded solve.
    fn shared_affine_for(
        &self,
        w: &[f64],
        frame: &FrameMoments,
        warm: Option<&Matrix2x3<f64>>,
    ) -> Option<Matrix2x3<f64>> {
        let (ss, sl) = self.blended(w, frame);
        let svd = ss.svd(true, true);
        let smax = svd.singular_values.max();
        let pinv = svd.pseudo_inverse(PINV_TOL * smax.max(1e-300)).ok()?;
        let free = sl.transpose() * pinv;
        Some(bounded_affine(&ss, &sl, free, self.cap, warm))
    }

    /// Fits one frame `l` (origin subtracted).
    pub fn fit_frame(&self, model: FitModel, l: &[DVec2]) -> FramePosture {
        let keys = &self.shapes;
        let m = keys.len();
        let frame = FrameMoments::new(l, keys);
        let (weights, affines) = match model {
            FitModel::Paper => {
                let affines: Vec<DAffine2> = self.projectors.iter().map(|q| apply_projector(l, q)).collect();
                let mats: Vec<Matrix2x3<f64>> = affines.iter().map(mat23).collect();
                (self.weights(&mats, &frame, None), affines)
            }
            FitModel::Shared => {
                // Two starts, each giving weights, each weight vector then given its best bounded affine: the closed
                // form (exact for data of the model's form) and the paper's weights (robust when the keys are far
                // from affinely independent). The better start is refined by alternation, which only lowers the
                // error.
                let closed = mat23(&self.shared_start(l));
                let w_closed = self.weights(&vec![closed; m], &frame, None);
                let per_key: Vec<Matrix2x3<f64>> =
                    self.projectors.iter().map(|q| mat23(&apply_projector(l, q))).collect();
                let w_paper = self.weights(&per_key, &frame, None);
                let start_error = |w: &[f64]| {
                    let a = self.shared_affine_for(w, &frame, None).unwrap_or(closed);
                    shared_error(l, keys, w, &a)
                };
                let fresh = if start_error(&w_paper) < start_error(&w_closed) {
                    w_paper
                } else {
                    w_closed
                };
                let (a, w, _) = self.alternate(l, &frame, closed, fresh);
                (w, vec![affine23(&a); m])
            }
        };
        let recon = blend(&weights, &affines, keys);
        let err = recon
            .iter()
            .zip(l)
            .map(|(p, q)| p.distance_squared(*q))
            .sum::<f64>()
            .sqrt();
        FramePosture {
            weights,
            affines,
            residual: err / norm(l).max(1e-300),
        }
    }

    /// The shared fit of frame `l` refined from the previous frame's weights `prev`, if it ends within
    /// [`CONTINUITY`] of `fitted`'s squared error and nearer `prev` (eq. 3 has near-equivalent solutions wherever
    /// keys resemble each other under some affine: this keeps the weights from flickering between them).
    fn refit_from(&self, l: &[DVec2], prev: &[f64], fitted: &FramePosture) -> Option<FramePosture> {
        if prev.len() != self.len() {
            return None;
        }
        let frame = FrameMoments::new(l, &self.shapes);
        let fallback = fitted.affines.first().map(mat23)?;
        let (a, w, e) = self.alternate(l, &frame, fallback, prev.to_vec());
        let fitted_error = (fitted.residual * norm(l)).powi(2);
        let near = |x: &[f64]| prev.iter().zip(x).map(|(p, q)| (p - q).abs()).sum::<f64>();
        if e > fitted_error * (1.0 + CONTINUITY) + 1e-300 || near(&w) >= near(&fitted.weights) {
            return None;
        }
        let affines = vec![affine23(&a); self.len()];
        let residual = (e.max(0.0)).sqrt() / norm(l).max(1e-300);
        Some(FramePosture {
            weights: w,
            affines,
            residual,
        })
    }

    /// The shared fit's alternation from weights `w`: the one bounded affine for the blended key, then the weights,
    /// while the squared error falls. Returns the affine, the weights and the squared error.
    fn alternate(
        &self,
        l: &[DVec2],
        frame: &FrameMoments,
        fallback: Matrix2x3<f64>,
        w: Vec<f64>,
    ) -> (Matrix2x3<f64>, Vec<f64>, f64) {
        let m = self.len();
        let a = self.shared_affine_for(&w, frame, None).unwrap_or(fallback);
        let err = shared_error(l, &self.shapes, &w, &a);
        let (mut a, mut w, mut err) = (a, w, err);
        for _ in 1..SHARED_ITERATIONS {
            let Some(a_next) = self.shared_affine_for(&w, frame, Some(&a)) else {
                break;
            };
            let w_next = self.weights(&vec![a_next; m], frame, Some(&w));
            // The error from the points: from the moments it would cancel to rounding near an exact fit.
            let e = shared_error(l, &self.shapes, &w_next, &a_next);
            if e.partial_cmp(&err) != Some(std::cmp::Ordering::Less) {
                break;
            }
            let gain = err - e;
            (a, w, err) = (a_next, w_next, e);
            if gain <= SHARED_TOL * err {
                break;
            }
        }
        (a, w, err)
    }

    /// The shared-affine model's closed-form start. Since sum w = 1, L = A_lin sum_m w_m K_m + t 1^T, linear in
    /// the products C_m = w_m A_lin and t: solve for them by least squares, then factor the C_m as w (x) A_lin by
    /// the best rank-1 approximation (exact when the data are of the model's form and the keys affinely
    /// independent).
    fn shared_start(&self, l: &[DVec2]) -> DAffine2 {
        let m = self.len();
        let mut coef = vec![DVec2::ZERO; 2 * m + 1];
        for (p, row) in l.iter().zip(&self.shared) {
            for (c, r) in coef.iter_mut().zip(row) {
                *c += *p * *r;
            }
        }
        // Row m of `stack` is vec(C_m) = (c11, c21, c12, c22).
        let stack = DMatrix::from_fn(m, 4, |r, c| {
            let col = coef[2 * r + c / 2];
            if c % 2 == 0 { col.x } else { col.y }
        });
        let svd = stack.svd(true, true);
        let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
            return DAffine2::IDENTITY;
        };
        let sum_u: f64 = u.column(0).sum();
        if sum_u.abs() < 1e-12 {
            return DAffine2::IDENTITY;
        }
        // w = u / sum(u), A_lin = sum(u) s0 v.
        let a = vt.row(0) * (sum_u * svd.singular_values[0]);
        DAffine2 {
            matrix2: DMat2::from_cols(DVec2::new(a[0], a[1]), DVec2::new(a[2], a[3])),
            translation: coef[2 * m],
        }
    }
}

/// The shared affine's stretch bound for a clip: its leaf length times its own growth (at least 1) and a little
/// headroom. A rigid or bending leaf seen from any side never looks longer than it is, so the affine of L = A sum w KL
/// (keys of unit midrib) need not stretch beyond the example's own frames: without the bound the keys and the affine
/// trade scale (a nearly edge-on blend of keys with a stretch of 6 to 15 times the leaf length), and a new leaf, whose
/// keys do not cancel the same way, is stretched with it.
pub fn stretch_cap(leaf_length: f64, own_growth: f64) -> f64 {
    leaf_length * own_growth.max(1.0) * CAP_HEADROOM
}

/// The best affine for the blended key's moments `ss` = S S^T and `sl` = S L^T (homogeneous) whose linear part's
/// largest singular value is at most `cap`; `free` is the unbounded optimum, returned when it is within the bound.
///
/// With the translation eliminated (t = (sum l - A sum s)/N), the linear part minimizes tr(A C A^T) - 2 tr(A D) with
/// C and D the centred moments, over the spectral-norm ball: a convex problem, solved by accelerated projected
/// gradient (Beck & Teboulle 2009, FISTA), the projection clamping the singular values, from `warm` when given.
fn bounded_affine(
    ss: &Matrix3<f64>,
    sl: &Matrix3x2<f64>,
    free: Matrix2x3<f64>,
    cap: f64,
    warm: Option<&Matrix2x3<f64>>,
) -> Matrix2x3<f64> {
    let lin = |m: &Matrix2x3<f64>| DMat2::from_cols(DVec2::new(m[(0, 0)], m[(1, 0)]), DVec2::new(m[(0, 1)], m[(1, 1)]));
    if !cap.is_finite() || super::plausible::sigma_max(lin(&free)) <= cap {
        return free;
    }
    let n = ss[(2, 2)].max(1e-300);
    let sx = DVec2::new(ss[(0, 2)], ss[(1, 2)]);
    let lsum = DVec2::new(sl[(2, 0)], sl[(2, 1)]);
    // C = centred S S^T (symmetric) and D^T = centred L S^T, as column-major 2 x 2 matrices.
    let c = DMat2::from_cols(
        DVec2::new(ss[(0, 0)], ss[(1, 0)]) - sx * (sx.x / n),
        DVec2::new(ss[(0, 1)], ss[(1, 1)]) - sx * (sx.y / n),
    );
    let dt = DMat2::from_cols(
        DVec2::new(sl[(0, 0)], sl[(0, 1)]) - lsum * (sx.x / n),
        DVec2::new(sl[(1, 0)], sl[(1, 1)]) - lsum * (sx.y / n),
    );
    // Largest eigenvalue of the symmetric C, in closed form.
    let (p, q, r) = (c.x_axis.x, c.y_axis.x, c.y_axis.y);
    let lambda = 0.5 * (p + r) + (0.25 * (p - r) * (p - r) + q * q).sqrt();
    let lipschitz = 2.0 * lambda.max(1e-300);
    let project = |a: DMat2| clamp_singular_values(a, cap);
    let mut a = project(lin(warm.unwrap_or(&free)));
    let (mut y, mut t) = (a, 1.0f64);
    for _ in 0..CAP_ITERATIONS {
        let grad = (y * c - dt) * 2.0;
        let next = project(y - grad * (1.0 / lipschitz));
        let t_next = (1.0 + (1.0 + 4.0 * t * t).sqrt()) / 2.0;
        y = next + (next - a) * ((t - 1.0) / t_next);
        let d = next - a;
        let moved = (d.x_axis.length_squared() + d.y_axis.length_squared()).sqrt();
        a = next;
        t = t_next;
        if moved <= CAP_TOLERANCE * cap {
            break;
        }
    }
    let tr = lsum / n - a * (sx / n);
    Matrix2x3::new(a.x_axis.x, a.y_axis.x, tr.x, a.x_axis.y, a.y_axis.y, tr.y)
}

/// The nearest matrix (Frobenius) to `a` whose singular values are at most `cap`: A V diag(min(1, cap / sigma)) V^T,
/// V the eigenvectors of A^T A, in closed form.
fn clamp_singular_values(a: DMat2, cap: f64) -> DMat2 {
    let ata = a.transpose() * a;
    let (p, q, r) = (ata.x_axis.x, ata.y_axis.x, ata.y_axis.y);
    let half = (0.25 * (p - r) * (p - r) + q * q).sqrt();
    let (l1, l2) = (0.5 * (p + r) + half, (0.5 * (p + r) - half).max(0.0));
    if l1 <= cap * cap {
        return a;
    }
    // Eigenvector of the larger eigenvalue: (q, l1 - p) or (l1 - r, q), whichever is better conditioned.
    let v1 = if (l1 - p).abs() > (l1 - r).abs() {
        DVec2::new(q, l1 - p)
    } else {
        DVec2::new(l1 - r, q)
    }
    .normalize_or(DVec2::X);
    let v2 = v1.perp();
    let f1 = cap / l1.sqrt();
    let f2 = if l2.sqrt() > cap { cap / l2.sqrt() } else { 1.0 };
    // V diag(f) V^T, then A times it.
    let m = DMat2::from_cols(v1 * (f1 * v1.x) + v2 * (f2 * v2.x), v1 * (f1 * v1.y) + v2 * (f2 * v2.y));
    a * m
}

/// ||L - A sum_m w_m KL_m||^2.
fn shared_error(l: &[DVec2], keys: &[Vec<DVec2>], w: &[f64], a: &Matrix2x3<f64>) -> f64 {
    let a = affine23(a);
    (0..l.len())
        .map(|i| {
            let s: DVec2 = keys.iter().zip(w).map(|(k, w)| k[i] * *w).sum();
            l[i].distance_squared(a.transform_point2(s))
        })
        .sum()
}

/// What every fit of one clip needs of the clip as a whole, computed once however many key sets are tried.
#[derive(Debug, Clone, Copy)]
struct ClipFacts {
    leaf_length: f64,
    own_growth: f64,
    /// +1 or -1: the sign of the side the example shows most (area-weighted). The library's generator projects its
    /// leaves seen from below, so their frames are mirror images of their rest shapes throughout.
    front: f64,
    /// |signed area| of the canonical rest shape.
    rest_area: f64,
}

impl ClipFacts {
    fn of(clip: &ExampleClip) -> Self {
        let canonical_area = |f: &[DVec2]| signed_area(&canonical(f, &clip.parts), &clip.parts);
        Self {
            leaf_length: clip.leaf_length(),
            own_growth: super::plausible::own_growth(clip),
            front: clip.frames.iter().map(|f| canonical_area(f)).sum::<f64>().signum(),
            rest_area: canonical_area(&clip.rest).abs().max(1e-300),
        }
    }
}

impl PostureFit {
    /// Fits `model` to every frame of a (valid) clip with the chosen keys.
    pub fn fit(clip: &ExampleClip, choice: &KeyChoice, model: FitModel) -> Result<Self, PostureError> {
        let keys = match choice {
            KeyChoice::Frames(f) => {
                if let Some(&bad) = f.iter().find(|&&k| k >= clip.frame_count()) {
                    return Err(PostureError::KeyFrameOutOfRange {
                        frame: bad,
                        frames: clip.frame_count(),
                    });
                }
                if f.is_empty() {
                    return Err(PostureError::NoKeys);
                }
                f.clone()
            }
            KeyChoice::Count(m) => {
                let mut fits = Self::greedy(clip, (*m).clamp(1, clip.frame_count()), model, 0.0);
                return Ok(fits
                    .pop()
                    .unwrap_or_else(|| Self::fit_keys(clip, &ClipFacts::of(clip), vec![0], model)));
            }
            KeyChoice::Auto { max } => return Ok(Self::fit_auto(clip, (*max).clamp(1, clip.frame_count()), model)),
        };
        Ok(Self::fit_keys(clip, &ClipFacts::of(clip), keys, model))
    }

    fn fit_keys(clip: &ExampleClip, facts: &ClipFacts, keys: Vec<usize>, model: FitModel) -> Self {
        let ClipFacts {
            leaf_length,
            own_growth,
            front,
            rest_area,
        } = *facts;
        let key_sides = keys
            .iter()
            .map(|&k| front * signed_area(&canonical(&clip.frames[k], &clip.parts), &clip.parts) / rest_area)
            .collect();
        let set = KeySet::new(keys.iter().map(|&k| canonical(&clip.frames[k], &clip.parts)).collect())
            .with_cap(stretch_cap(leaf_length, own_growth));
        let rank_deficient_keys = keys
            .iter()
            .zip(&set.deficient)
            .filter(|(_, d)| **d)
            .map(|(k, _)| *k)
            .collect();
        // Frames are fitted independently (in parallel); then a frame whose weights jump from its predecessor's is
        // refined again from them, keeping a near-equivalent solution nearer them (see `KeySet::refit_from`). Each
        // refit starts from its predecessor's first fit, so the refits too are independent: the same on any number of
        // threads.
        let fresh: Vec<FramePosture> = (0..clip.frame_count())
            .into_par_iter()
            .map(|f| set.fit_frame(model, &centred_frame(clip, f)))
            .collect();
        let frames: Vec<FramePosture> = if model == FitModel::Shared {
            (0..fresh.len())
                .into_par_iter()
                .map(|f| {
                    let Some(prev) = f.checked_sub(1).map(|p| &fresh[p].weights) else {
                        return fresh[f].clone();
                    };
                    let jump: f64 = prev.iter().zip(&fresh[f].weights).map(|(a, b)| (a - b).abs()).sum();
                    let again = (jump > REFIT_JUMP)
                        .then(|| set.refit_from(&centred_frame(clip, f), prev, &fresh[f]))
                        .flatten();
                    again.unwrap_or_else(|| fresh[f].clone())
                })
                .collect()
        } else {
            fresh
        };
        Self {
            model,
            keys,
            key_shapes: set.shapes,
            frames,
            rank_deficient_keys,
            leaf_length,
            own_growth,
            key_sides,
            side_terms: Derived::default(),
        }
    }

    /// Fits with 1, 2, ... up to `max` keys: the first key is the frame nearest the rest shape (see
    /// [`nearest_rest_frame`]), and each next key is the frame the keys so far fit worst, so keys go where the clip
    /// needs them. Stops early once the mean residual is below `enough`.
    fn greedy(clip: &ExampleClip, max: usize, model: FitModel, enough: f64) -> Vec<Self> {
        let facts = ClipFacts::of(clip);
        let mut keys = vec![nearest_rest_frame(clip)];
        let mut fits: Vec<Self> = Vec::new();
        while keys.len() <= max {
            let fit = Self::fit_keys(clip, &facts, keys.clone(), model);
            let worst = fit
                .frames
                .iter()
                .enumerate()
                .filter(|(f, _)| !keys.contains(f))
                .max_by(|a, b| a.1.residual.total_cmp(&b.1.residual).then(b.0.cmp(&a.0)))
                .map(|(f, p)| (f, p.residual));
            let done = fit.mean_residual() <= enough;
            fits.push(fit);
            match worst {
                // A frame fitted to rounding needs no key of its own.
                Some((f, r)) if !done && r > 1e-9 => keys.push(f),
                _ => break,
            }
        }
        fits
    }

    /// Chooses M at the knee of the mean residual over [`greedy`](Self::greedy) key sets: the smallest M whose
    /// residual is below half the accuracy goal, or within 25% of the best residual of up to `max` keys.
    fn fit_auto(clip: &ExampleClip, max: usize, model: FitModel) -> Self {
        let mut fits = Self::greedy(clip, max, model, 1e-4);
        let floor = fits.iter().map(|f| f.mean_residual()).fold(f64::INFINITY, f64::min);
        let accept = RESIDUAL_FINE.max(KNEE_SHARE * floor);
        let pick = fits
            .iter()
            .position(|f| f.mean_residual() <= accept)
            .unwrap_or(fits.len() - 1);
        fits.swap_remove(pick)
    }

    /// Mean of the per-frame residuals.
    pub fn mean_residual(&self) -> f64 {
        self.frames.iter().map(|f| f.residual).sum::<f64>() / self.frames.len().max(1) as f64
    }

    /// Largest per-frame residual.
    pub fn max_residual(&self) -> f64 {
        self.frames.iter().map(|f| f.residual).fold(0.0, f64::max)
    }
}

/// The signed area of a drawing's margin polygon (shoelace formula): its sign says which side faces the viewer.
pub fn signed_area(points: &[DVec2], parts: &crate::example::Parts) -> f64 {
    let margin = &points[parts.margin.0..parts.margin.1];
    let n = margin.len();
    (0..n).map(|i| margin[i].perp_dot(margin[(i + 1) % n])).sum::<f64>() / 2.0
}

impl PostureFit {
    /// Which side a pose with these weights and affines shows: negative for the leaf's back.
    pub fn side(&self, weights: &[f64], affines: &[DAffine2]) -> f64 {
        self.side_of(weights.iter().zip(affines).map(|(w, a)| (*w, a.matrix2)))
    }

    /// [`PostureFit::side`] between frames `k` and `k + 1` at share `u` in 0..1, as a pose there interpolates them
    /// (the products w_m A_m interpolate, so A_m = (x P + y Q) / w with x = w_m(k) (1 - u), y = w_m(k + 1) u and w
    /// their interpolated weight), from terms derived once per fit: w det(A_m) = det(x P + y Q) / w, a quadratic in
    /// x and y whose three coefficients are the table's. The same sum as [`PostureFit::side_of`] over the
    /// interpolated keys, up to rounding, for a placement that needs only the side. `None` where the frames do not
    /// all have one weight and affine per key, or `k` is past the last frame.
    #[inline]
    pub fn side_between(&self, k: usize, u: f64) -> Option<f64> {
        let t = self
            .side_terms
            .0
            .get_or_init(|| SideTerms::of(&self.frames, &self.key_sides));
        let m = t.keys;
        if m == 0 {
            // No table: the frames do not all have one weight and affine per key.
            return None;
        }
        let k1 = (k + 1).min(self.frames.len().checked_sub(1)?);
        let (a, b) = (self.frames.get(k)?, &self.frames[k1]);
        let here = t.terms.get(k * m..(k + 1) * m)?;
        let next = t.terms.get(k1 * m..(k1 + 1) * m)?;
        let mut sum = 0.0;
        for j in 0..m {
            let (wa, wb) = (a.weights[j], b.weights[j]);
            let w = wa + (wb - wa) * u;
            let [dp, mixed] = here[j];
            sum += if u != 0.0 && w > 1e-12 {
                let (x, y) = (wa * (1.0 - u), wb * u);
                (x * (x * dp + y * mixed) + y * y * next[j][0]) / w
            } else {
                // Frame k's own affine, as the interpolation takes it where the weight vanishes.
                w * dp
            };
        }
        Some(sum)
    }

    /// What [`PostureFit::side_between`] reads, per frame and key in frame order: the key's weight w_m and its two
    /// side terms (det P times the key's side, and the mixed term with the next frame's affine), for a GPU that
    /// takes the side itself. `None` where the fit has no side table (see [`PostureFit::side_between`]).
    pub fn side_rows(&self) -> Option<(usize, Vec<[f64; 3]>)> {
        let t = self
            .side_terms
            .0
            .get_or_init(|| SideTerms::of(&self.frames, &self.key_sides));
        let m = t.keys;
        if m == 0 || t.terms.len() != self.frames.len() * m {
            return None;
        }
        let rows = self
            .frames
            .iter()
            .enumerate()
            .flat_map(|(k, f)| (0..m).map(move |j| (k, j, f.weights[j])))
            .map(|(k, j, w)| {
                let [dp, mixed] = t.terms[k * m + j];
                [w, dp, mixed]
            })
            .collect();
        Some((m, rows))
    }

    /// [`PostureFit::side`] from each key's weight and linear part, in key order (a placement needs no more).
    #[inline]
    pub fn side_of(&self, keys: impl Iterator<Item = (f64, DMat2)>) -> f64 {
        keys.enumerate()
            .map(|(m, (w, a))| w * a.determinant() * self.key_sides.get(m).copied().unwrap_or(1.0))
            .sum()
    }
}

/// The frame whose canonical shape (position, midrib direction and length normalized) is nearest the rest
/// shape's. As the first key it makes the retarget of a flat drawing onto it nearly a similarity, so the new leaf
/// keeps its drawn proportions there (issue 13: width over length within 10% at the key nearest the rest shape).
pub fn nearest_rest_frame(clip: &ExampleClip) -> usize {
    let rest = canonical(&clip.rest, &clip.parts);
    let d: Vec<f64> = clip
        .frames
        .iter()
        .map(|f| {
            -canonical(f, &clip.parts)
                .iter()
                .zip(&rest)
                .map(|(a, b)| a.distance_squared(*b))
                .sum::<f64>()
        })
        .collect();
    argmax(&d)
}

fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .map_or(0, |x| x.0)
}
