//! Plausibility of posed leaves (issue 13): a rigid or bending leaf seen from any side never looks longer than it is,
//! so a posed leaf may not exceed its drawing's extent by more than the example's own frames exceed their rest shape.
//!
//! The bound is a property of the model, not a clamp on the output: the shared fit bounds the affine's stretch
//! ([`super::fit`]), the retarget bounds each key ([`super::Retarget::from_drawing`]), and poses between example
//! frames are convex blends of the frames' poses (`anim`), which are never larger than the larger of the two.

use glam::DVec2;

use super::canonical::canonical;
use super::fit::PostureFit;
use super::retarget::Retarget;
use crate::example::{ExampleClip, Parts};
use crate::trajectory::ArcPath;

/// The growth every leaf may show whatever its example: foreshortening and bending only shrink a leaf, but a
/// cartoon example's squash-and-stretch and the thin-plate bend onto a key may enlarge it a little.
pub const MIN_BOUND: f64 = 1.2;
/// Headroom over the example's own growth.
pub const OWN_HEADROOM: f64 = 1.05;

/// The largest distance between two points of a set (its diameter): the "extent" the growth bound is written in.
pub fn extent(points: &[DVec2]) -> f64 {
    let mut best = 0.0f64;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            best = best.max(a.distance_squared(*b));
        }
    }
    best.sqrt()
}

/// The example's own growth: its largest frame extent over its rest shape's extent.
pub fn own_growth(clip: &ExampleClip) -> f64 {
    let rest = extent(&clip.rest).max(1e-300);
    clip.frames.iter().map(|f| extent(f) / rest).fold(1.0, f64::max)
}

/// The largest growth a leaf posed from `clip` may show: max(1.2, 1.05 x the example's own growth), times the
/// squash-and-stretch a clip or group asks for explicitly (`stretch`, see `anim::Stretch`).
pub fn growth_bound(own_growth: f64, stretch: Option<f64>) -> f64 {
    MIN_BOUND.max(OWN_HEADROOM * own_growth) * stretch.unwrap_or(1.0).max(1.0)
}

/// What [`report`] measures of one example and one leaf.
#[derive(Debug, Clone, PartialEq)]
pub struct PostureReport {
    /// The example's own growth over its rest shape.
    pub own_growth: f64,
    /// The bound the leaf is held to ([`growth_bound`] without stretch).
    pub bound: f64,
    /// The leaf's largest posed extent, over all example frames, over its drawing's extent (the drawing is in the
    /// example's units).
    pub growth: f64,
    /// Largest singular value of the fitted affines' linear part, over the example's leaf length.
    pub stretch: f64,
    /// Largest L1 change of the weights between consecutive frames.
    pub jump_weights: f64,
    /// Median L1 change of the weights between consecutive frames.
    pub jump_weights_median: f64,
    /// Largest change of the fitted example pose between consecutive frames (RMS per point over the leaf length).
    pub jump_pose: f64,
    /// The same for the example's own frames: a fit that does not flicker jumps no more than its data.
    pub jump_data: f64,
    /// The retargeted key nearest the rest shape: its midrib length over the drawing's, relative to the example key's
    /// over its rest shape's (1: the drawn length kept as the example keeps its own).
    pub midrib_ratio: f64,
    /// The same key: its width over length over the drawing's, relative to the example key's over its rest shape's.
    pub aspect_ratio: f64,
}

/// Width (across the midrib chord) over midrib arc length of a drawing with `parts`.
fn aspect(points: &[DVec2], parts: &Parts) -> (f64, f64) {
    let mid = &points[parts.midrib.0..parts.midrib.1];
    let len = ArcPath::new(mid).length().max(1e-300);
    let dir = (mid[mid.len() - 1] - mid[0]).normalize_or(DVec2::X);
    let normal = dir.perp();
    let (lo, hi) = points.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        let d = p.dot(normal);
        (lo.min(d), hi.max(d))
    });
    (len, (hi - lo) / len)
}

/// Measures a fit and one retargeted leaf (`drawing` with `parts`, the drawing `target` was made from).
pub fn report(
    clip: &ExampleClip,
    fit: &PostureFit,
    target: &Retarget,
    drawing: &[DVec2],
    parts: &Parts,
) -> PostureReport {
    let own = own_growth(clip);
    let ell = clip.leaf_length().max(1e-300);
    // The drawing's coordinates are in the example's units (see `Retarget::from_drawing`).
    let drawn_extent = extent(drawing).max(1e-300);
    let growth = fit
        .frames
        .iter()
        .map(|f| extent(&target.pose(f)) / drawn_extent)
        .fold(0.0, f64::max);
    let stretch = fit
        .frames
        .iter()
        .flat_map(|f| f.affines.iter())
        .map(|a| sigma_max(a.matrix2) / ell)
        .fold(0.0, f64::max);
    // Flicker: the weights' jumps, and the fitted poses' jumps against the example's own (points relative to O, RMS
    // per point over the leaf length): a fit that jumps between equivalent solutions shows weight jumps the data
    // do not.
    let rms = |a: &[DVec2], b: &[DVec2]| {
        (a.iter().zip(b).map(|(p, q)| p.distance_squared(*q)).sum::<f64>() / a.len().max(1) as f64).sqrt() / ell
    };
    let fitted: Vec<Vec<DVec2>> = fit
        .frames
        .iter()
        .map(|f| super::fit::blend(&f.weights, &f.affines, &fit.key_shapes))
        .collect();
    let data: Vec<Vec<DVec2>> = (0..clip.frame_count())
        .map(|f| super::fit::centred_frame(clip, f))
        .collect();
    let mut weight_jumps = Vec::new();
    let (mut jump_pose, mut jump_data) = (0.0f64, 0.0f64);
    for f in 1..fit.frames.len() {
        let (a, b) = (&fit.frames[f - 1], &fit.frames[f]);
        weight_jumps.push(
            a.weights
                .iter()
                .zip(&b.weights)
                .map(|(x, y)| (x - y).abs())
                .sum::<f64>(),
        );
        jump_pose = jump_pose.max(rms(&fitted[f - 1], &fitted[f]));
        jump_data = jump_data.max(rms(&data[f - 1], &data[f]));
    }
    weight_jumps.sort_by(f64::total_cmp);
    let jump_weights = weight_jumps.last().copied().unwrap_or(0.0);
    let jump_weights_median = weight_jumps.get(weight_jumps.len() / 2).copied().unwrap_or(0.0);
    // The key nearest the rest shape, by the example's own keys; its proportions against the drawing's, over the
    // example key's against its rest shape (a key seen foreshortened narrows the new leaf as much, no more).
    let rest = canonical(&clip.rest, &clip.parts);
    let nearest = fit
        .key_shapes
        .iter()
        .enumerate()
        .map(|(m, k)| (m, k.iter().zip(&rest).map(|(a, b)| a.distance_squared(*b)).sum::<f64>()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(m, _)| m);
    let (len_drawn, aspect_drawn) = aspect(drawing, parts);
    let (len_rest, aspect_rest) = aspect(&rest, &clip.parts);
    let (len_key, aspect_key) = fit
        .key_shapes
        .get(nearest)
        .map_or((len_rest, aspect_rest), |k| aspect(k, &clip.parts));
    let (len_new, aspect_new) = target
        .keys
        .get(nearest)
        .map_or((len_drawn / ell, aspect_drawn), |k| aspect(k, parts));
    PostureReport {
        own_growth: own,
        bound: growth_bound(own, None),
        growth,
        stretch,
        jump_weights,
        jump_weights_median,
        jump_pose,
        jump_data,
        midrib_ratio: (len_new * ell / len_drawn) / (len_key / len_rest),
        aspect_ratio: (aspect_new / aspect_drawn) / (aspect_key / aspect_rest),
    }
}

/// Largest singular value of a 2 x 2 matrix, in closed form.
pub fn sigma_max(m: glam::DMat2) -> f64 {
    singular_values(m).0
}

/// Singular values (largest first) of a 2 x 2 matrix, in closed form: with E = (a + d)/2, F = (a - d)/2,
/// G = (c + b)/2, H = (c - b)/2 for m = [a b; c d], sigma = sqrt(E^2 + H^2) +- sqrt(F^2 + G^2) (Blinn, "Consider the
/// lowly 2x2 matrix", 1996).
pub fn singular_values(m: glam::DMat2) -> (f64, f64) {
    let (a, b, c, d) = (m.x_axis.x, m.y_axis.x, m.x_axis.y, m.y_axis.y);
    let e = (a + d) / 2.0;
    let f = (a - d) / 2.0;
    let g = (c + b) / 2.0;
    let h = (c - b) / 2.0;
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    (q + r, (q - r).abs())
}
