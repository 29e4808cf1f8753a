//! Posture (paper section IV): the leaf's non-rigid shape per frame as affine transforms plus key-posture
//! interpolation, L(t) = sum_m w_m A_m KL_m (eq. 3), fitted to an example (eqs. 4-6) and retargeted onto a new
//! leaf (eq. 7).

pub mod canonical;
pub mod fit;
pub mod plausible;
pub mod qp;
pub mod retarget;

pub use fit::{FitModel, FramePosture, KeyChoice, PostureFit};
pub use retarget::{Retarget, ThinPlate};

/// Why a posture fit or retarget cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PostureError {
    /// A key frame index past the clip's end.
    #[error("key frame {frame} is out of range (the clip has {frames} frames)")]
    KeyFrameOutOfRange {
        /// The frame asked for.
        frame: usize,
        /// Frames in the clip.
        frames: usize,
    },
    /// No key frames given.
    #[error("at least one key posture is needed")]
    NoKeys,
    /// Hand-drawn keys do not match the example's key count.
    #[error("{drawn} key postures drawn, but the example fit has {keys} keys")]
    KeyCount {
        /// Drawings given.
        drawn: usize,
        /// Keys in the fit.
        keys: usize,
    },
    /// Hand-drawn keys with different point counts.
    #[error("key posture {key} has {got} points, the first has {expected}: the keys must correspond point by point")]
    KeyPointCount {
        /// Key index.
        key: usize,
        /// Its point count.
        got: usize,
        /// The first key's point count.
        expected: usize,
    },
}
