//! Fitting posture parameters to an example clip (paper section IV.B): key postures KL_m, and per frame the
//! affines A_m and weights w_m of L(t) = sum_m w_m A_m KL_m (eq. 3).

use glam::{DAffine2, DMat2, DVec2};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::PostureError;
use super::canonical::canonical;
use super::qp::simplex_qp;
use crate::example::ExampleClip;

/// Which model of eq. (3) to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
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
}

/// How the key postures are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyChoice {
    /// These frames.
    Frames(Vec<usize>),
    /// This many, chosen as the extreme shapes of the motion.
    Count(usize),
    /// As many as the residual knee says, at most `max`.
    Auto {
        /// Upper bound on M.
        max: usize,
    },
}

/// One frame L(t) with O(t) subtracted (the affines carry rotation and scale, so a tumbling leaf keeps tumbling).
pub fn centred_frame(clip: &ExampleClip, f: usize) -> Vec<DVec2> {
    let o = clip.origin_of(&clip.frames[f]);
    clip.frames[f].iter().map(|p| *p - o).collect()
}

/// A posture matrix as 3 x N homogeneous columns [x; y; 1].
fn homogeneous(points: &[DVec2]) -> DMatrix<f64> {
    DMatrix::from_fn(3, points.len(), |r, c| match r {
        0 => points[c].x,
        1 => points[c].y,
        _ => 1.0,
    })
}

fn affine_from(m: &DMatrix<f64>) -> DAffine2 {
    DAffine2 {
        matrix2: DMat2::from_cols(DVec2::new(m[(0, 0)], m[(1, 0)]), DVec2::new(m[(0, 1)], m[(1, 1)])),
        translation: DVec2::new(m[(0, 2)], m[(1, 2)]),
    }
}

/// Least-squares affine mapping the 3xN `from` onto the 2xN `to`: eq. (6), A = L KL^T (KL KL^T)^+.
/// Also says whether KL KL^T was rank-deficient.
fn fit_affine(to: &DMatrix<f64>, from: &DMatrix<f64>) -> (DAffine2, bool) {
    let gram = from * from.transpose();
    let svd = gram.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let deficient = svd.singular_values.iter().any(|s| *s <= PINV_TOL * smax);
    let pinv = svd
        .pseudo_inverse(PINV_TOL * smax.max(1e-300))
        .unwrap_or_else(|_| DMatrix::zeros(3, 3));
    (affine_from(&(to * from.transpose() * pinv)), deficient)
}

fn as_matrix(points: &[DVec2]) -> DMatrix<f64> {
    DMatrix::from_fn(2, points.len(), |r, c| if r == 0 { points[c].x } else { points[c].y })
}

fn norm(points: &[DVec2]) -> f64 {
    points.iter().map(|p| p.length_squared()).sum::<f64>().sqrt()
}

/// sum_m w_m A_m KL_m: eq. (3), and eq. (7) with KL* in place of KL.
pub fn blend(weights: &[f64], affines: &[DAffine2], keys: &[Vec<DVec2>]) -> Vec<DVec2> {
    let n = keys.first().map_or(0, |k| k.len());
    let mut out = vec![DVec2::ZERO; n];
    for ((w, a), key) in weights.iter().zip(affines).zip(keys) {
        if *w == 0.0 {
            continue;
        }
        for (o, p) in out.iter_mut().zip(key) {
            *o += a.transform_point2(*p) * *w;
        }
    }
    out
}

/// The simplex-constrained weights that best combine the posed keys `posed[m]` into `target` (eq. 4).
fn weights_for(target: &[DVec2], posed: &[Vec<DVec2>]) -> Vec<f64> {
    let m = posed.len();
    let mut h = DMatrix::zeros(m, m);
    let mut f = DVector::zeros(m);
    for a in 0..m {
        for b in a..m {
            let v: f64 = posed[a].iter().zip(&posed[b]).map(|(p, q)| p.dot(*q)).sum();
            h[(a, b)] = v;
            h[(b, a)] = v;
        }
        f[a] = posed[a].iter().zip(target).map(|(p, q)| p.dot(*q)).sum();
    }
    simplex_qp(&h, &f).iter().copied().collect()
}

/// Fits the parameters of one frame `l` (origin subtracted) against canonical keys.
pub fn fit_frame(model: FitModel, l: &[DVec2], keys: &[Vec<DVec2>], key_h: &[DMatrix<f64>]) -> FramePosture {
    let lm = as_matrix(l);
    let affines: Vec<DAffine2> = match model {
        FitModel::Paper => key_h.iter().map(|k| fit_affine(&lm, k).0).collect(),
        FitModel::Shared => vec![shared_affine(l, keys, &lm); keys.len()],
    };
    let mut affines = affines;
    let mut weights;
    let mut iterations = if model == FitModel::Shared {
        SHARED_ITERATIONS
    } else {
        1
    };
    loop {
        let posed: Vec<Vec<DVec2>> = affines
            .iter()
            .zip(keys)
            .map(|(a, k)| k.iter().map(|p| a.transform_point2(*p)).collect())
            .collect();
        weights = weights_for(l, &posed);
        iterations -= 1;
        if iterations == 0 {
            break;
        }
        // Shared model: refit the one affine to the blended key, then the weights again.
        let s: Vec<DVec2> = blend(&weights, &vec![DAffine2::IDENTITY; keys.len()], keys);
        let a = fit_affine(&lm, &homogeneous(&s)).0;
        if affines[0].abs_diff_eq(a, 1e-15) {
            break;
        }
        affines = vec![a; keys.len()];
    }
    let recon = blend(&weights, &affines, keys);
    let err: f64 = recon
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

/// The shared-affine model's closed-form start. Since sum w = 1, L = A_lin sum_m w_m K_m + t 1^T, linear in the
/// products C_m = w_m A_lin and t: solve for them by least squares, then factor the C_m as w (x) A_lin by the
/// best rank-1 approximation (exact when the data are of the model's form and the keys affinely independent).
fn shared_affine(l: &[DVec2], keys: &[Vec<DVec2>], lm: &DMatrix<f64>) -> DAffine2 {
    let m = keys.len();
    let n = l.len();
    let basis = DMatrix::from_fn(2 * m + 1, n, |r, c| {
        if r == 2 * m {
            1.0
        } else {
            let p = keys[r / 2][c];
            if r % 2 == 0 { p.x } else { p.y }
        }
    });
    let gram = &basis * basis.transpose();
    let smax = gram.norm();
    let Ok(pinv) = gram.pseudo_inverse(PINV_TOL * smax.max(1e-300)) else {
        return DAffine2::IDENTITY;
    };
    let coef = lm * basis.transpose() * pinv; // 2 x (2M+1)
    // Row m of `stack` is vec(C_m) = (c11, c21, c12, c22).
    let stack = DMatrix::from_fn(m, 4, |r, c| coef[(c % 2, 2 * r + c / 2)]);
    let svd = stack.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return DAffine2::IDENTITY;
    };
    let (s0, u0, v0) = (svd.singular_values[0], u.column(0), vt.row(0));
    let sum_u: f64 = u0.sum();
    if sum_u.abs() < 1e-12 {
        return DAffine2::IDENTITY;
    }
    // w = u / sum(u), A_lin = sum(u) s0 v.
    let a = v0 * (sum_u * s0);
    DAffine2 {
        matrix2: DMat2::from_cols(DVec2::new(a[0], a[1]), DVec2::new(a[2], a[3])),
        translation: DVec2::new(coef[(0, 2 * m)], coef[(1, 2 * m)]),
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
            KeyChoice::Count(m) => extreme_frames(clip, (*m).clamp(1, clip.frame_count())),
            KeyChoice::Auto { max } => return Ok(Self::fit_auto(clip, (*max).clamp(1, clip.frame_count()), model)),
        };
        Ok(Self::fit_keys(clip, keys, model))
    }

    fn fit_keys(clip: &ExampleClip, keys: Vec<usize>, model: FitModel) -> Self {
        let key_shapes: Vec<Vec<DVec2>> = keys.iter().map(|&k| canonical(&clip.frames[k], &clip.parts)).collect();
        let key_h: Vec<DMatrix<f64>> = key_shapes.iter().map(|k| homogeneous(k)).collect();
        let rank_deficient_keys = keys
            .iter()
            .zip(&key_h)
            .filter(|(_, h)| fit_affine(&DMatrix::zeros(2, h.ncols()), h).1)
            .map(|(k, _)| *k)
            .collect();
        let frames = (0..clip.frame_count())
            .map(|f| fit_frame(model, &centred_frame(clip, f), &key_shapes, &key_h))
            .collect();
        Self {
            model,
            keys,
            key_shapes,
            frames,
            rank_deficient_keys,
        }
    }

    /// Chooses M by the knee of the mean residual: keys are added (extreme shapes first) until one more would cut
    /// the mean residual by less than a quarter, or it is already below 0.1%.
    fn fit_auto(clip: &ExampleClip, max: usize, model: FitModel) -> Self {
        let order = extreme_frames(clip, max);
        let mut best = Self::fit_keys(clip, order[..1].to_vec(), model);
        for m in 2..=order.len() {
            if best.mean_residual() < 1e-3 {
                break;
            }
            let next = Self::fit_keys(clip, order[..m].to_vec(), model);
            if next.mean_residual() > 0.75 * best.mean_residual() {
                break;
            }
            best = next;
        }
        best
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

/// The extreme shapes of the motion: farthest-point selection in shape space after affine alignment. The first
/// key is the frame farthest from the mean canonical shape; each next one is the frame whose affine-aligned
/// distance to its nearest chosen key is largest.
pub fn extreme_frames(clip: &ExampleClip, m: usize) -> Vec<usize> {
    let shapes: Vec<Vec<DVec2>> = clip.frames.iter().map(|f| canonical(f, &clip.parts)).collect();
    let n = clip.point_count();
    let mut mean = vec![DVec2::ZERO; n];
    for s in &shapes {
        for (a, p) in mean.iter_mut().zip(s) {
            *a += *p / shapes.len() as f64;
        }
    }
    let dist_to = |key: &[DVec2]| -> Vec<f64> {
        let kh = homogeneous(key);
        shapes
            .iter()
            .map(|s| {
                let (a, _) = fit_affine(&as_matrix(s), &kh);
                key.iter()
                    .zip(s)
                    .map(|(p, q)| a.transform_point2(*p).distance_squared(*q))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    };
    let from_mean = dist_to(&mean);
    let first = argmax(&from_mean);
    let mut keys = vec![first];
    let mut nearest = dist_to(&shapes[first]);
    while keys.len() < m {
        let k = argmax(&nearest);
        if nearest[k] <= 1e-12 {
            break;
        }
        keys.push(k);
        for (d, e) in nearest.iter_mut().zip(dist_to(&shapes[k])) {
            *d = d.min(e);
        }
    }
    keys
}

fn argmax(v: &[f64]) -> usize {
    v.iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
        .map_or(0, |x| x.0)
}
