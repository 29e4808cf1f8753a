//! The canonical leaf frame of key postures: origin O (one third along the midrib), x along the midrib from base to
//! tip, unit midrib length (without it a key drawn elsewhere or at another size drags an
//! offset into every retargeted frame).

use glam::{DAffine2, DVec2};

use crate::example::Parts;
use crate::example::clip::ORIGIN_FRACTION;
use crate::trajectory::ArcPath;

/// The similarity that takes a drawing into its canonical frame, or `None` when its midrib has no length.
pub fn to_canonical(points: &[DVec2], parts: &Parts) -> Option<DAffine2> {
    let mid = ArcPath::new(&points[parts.midrib.0..parts.midrib.1]);
    let len = mid.length();
    if len <= 1e-12 {
        return None;
    }
    let origin = mid.at(len * ORIGIN_FRACTION);
    let m = mid.points();
    let dir = (m[m.len() - 1] - m[0]).normalize_or(DVec2::X);
    // Rotate the midrib direction onto +x, scale to unit length, origin to 0.
    let rot = DAffine2::from_angle(-dir.to_angle());
    Some(DAffine2::from_scale(DVec2::splat(1.0 / len)) * rot * DAffine2::from_translation(-origin))
}

/// The drawing in its canonical frame (unchanged if its midrib has no length).
pub fn canonical(points: &[DVec2], parts: &Parts) -> Vec<DVec2> {
    match to_canonical(points, parts) {
        Some(t) => points.iter().map(|p| t.transform_point2(*p)).collect(),
        None => points.to_vec(),
    }
}
