//! Kinematic sketch clips: a drawn leaf moved along a swinging path with changing posture, the way an animator
//! roughs out a falling leaf before refining it.
//!
//! These are not physics (the example-library generator is); they exist so the trajectory and posture stages have
//! real, fully known input: every sketch records the trend it was built on, so trend extraction can be scored
//! against ground truth.

use std::f64::consts::{PI, TAU};

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::clip::{DetailKind, ExampleClip, ORIGIN_FRACTION, Parts};

/// Parameters of a sketch clip. Lengths are in leaf lengths (the clip's leaf is one unit long), times in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Sketch {
    /// Clip name.
    pub name: String,
    /// Detail style.
    pub kind: DetailKind,
    /// Clip length in seconds.
    pub seconds: f64,
    /// Frames per second.
    pub fps: f64,
    /// Mean descent speed (leaf lengths per second).
    pub descent_speed: f64,
    /// Period of one full swing cycle (flutter, spiral, none) or one full turn (tumble).
    pub period: f64,
    /// Swing half-width.
    pub amplitude: f64,
    /// Lateral drift speed of the trend.
    pub drift: f64,
    /// Lateral acceleration of the trend: a curved drift, so trend extraction has something to get wrong.
    pub drift_curvature: f64,
    /// Seed for the chaotic kind's irregular motion.
    pub seed: u64,
}

/// A sketch clip together with the trend it was built on.
#[derive(Debug, Clone)]
pub struct SketchClip {
    /// The clip.
    pub clip: ExampleClip,
    /// The true trend D'(t) at each frame (the origin's path without its detail).
    pub true_trend: Vec<DVec2>,
}

impl Sketch {
    /// A sketch of `kind` with sensible defaults for that kind.
    pub fn of_kind(kind: DetailKind) -> Self {
        let (period, amplitude, drift, speed) = match kind {
            DetailKind::None => (4.0, 0.25, 0.1, 1.0),
            DetailKind::Flutter => (1.8, 1.4, 0.15, 1.1),
            DetailKind::Tumble => (1.2, 0.25, 0.9, 1.6),
            DetailKind::Spiral => (2.4, 1.2, 0.05, 0.9),
            DetailKind::Chaotic => (1.6, 1.0, 0.2, 1.3),
        };
        Self {
            name: format!("{}_sketch", kind.name()),
            kind,
            seconds: 14.0,
            fps: 30.0,
            descent_speed: speed,
            period,
            amplitude,
            drift,
            drift_curvature: 0.02,
            seed: 7,
        }
    }

    /// Builds the clip.
    pub fn build(&self) -> SketchClip {
        let leaf = LeafOutline::standard();
        let n = (self.seconds * self.fps).round() as usize + 1;
        let chaos = Chaos::new(self.seed);
        let mut frames = Vec::with_capacity(n);
        let mut true_trend = Vec::with_capacity(n);
        for f in 0..n {
            let t = f as f64 / self.fps;
            let trend = DVec2::new(self.drift * t + self.drift_curvature * t * t, -self.descent_speed * t);
            let pose = self.pose(t, &chaos);
            frames.push(leaf.posed(&pose, trend + pose.offset));
            true_trend.push(trend);
        }
        let clip = ExampleClip {
            name: self.name.clone(),
            kind: self.kind,
            fps: self.fps,
            parts: leaf.parts,
            rest: leaf.rest.clone(),
            frames,
            accents: None,
            stretch: None,
        };
        SketchClip { clip, true_trend }
    }

    /// The detail offset and leaf posture at time `t`.
    fn pose(&self, t: f64, chaos: &Chaos) -> Pose {
        let a = self.amplitude;
        let phi = TAU * t / self.period;
        match self.kind {
            DetailKind::None => Pose {
                offset: DVec2::new(a * phi.sin(), 0.0),
                angle: 0.15 * phi.cos(),
                ..Pose::FLAT
            },
            DetailKind::Flutter => Pose {
                // A pendulum swing: the leaf dips through the middle and rises at the ends.
                offset: DVec2::new(a * phi.sin(), -0.18 * a * (2.0 * phi).cos()),
                angle: 0.55 * phi.sin(),
                width: 0.45 + 0.55 * phi.sin().abs(),
                bend: 0.25 * phi.cos(),
                scale: 1.0,
            },
            DetailKind::Tumble => Pose {
                // End over end: a full turn per period, a glide dip every half turn.
                offset: DVec2::new(0.3 * a * (2.0 * phi).sin(), a * (2.0 * phi).cos()),
                angle: phi,
                width: phi.cos(),
                bend: 0.15 * (2.0 * phi).sin(),
                scale: 1.0,
            },
            DetailKind::Spiral => Pose {
                // A helix about the vertical, seen from the side: nearer is bigger.
                offset: DVec2::new(a * phi.sin(), 0.0),
                angle: 0.3 + 0.2 * phi.sin(),
                width: 0.5 + 0.5 * phi.cos().abs(),
                bend: 0.1 * phi.sin(),
                scale: 1.0 + 0.2 * phi.cos(),
            },
            DetailKind::Chaotic => {
                let (x, angle) = chaos.at(t, self.period);
                Pose {
                    offset: DVec2::new(a * x, -0.15 * a * (2.0 * phi).cos() * x.abs()),
                    angle,
                    width: 0.3 + 0.7 * (0.5 * angle).cos().abs(),
                    bend: 0.3 * (1.3 * phi).sin(),
                    scale: 1.0,
                }
            }
        }
    }
}

/// How the drawn leaf sits in one frame.
#[derive(Debug, Clone, Copy)]
struct Pose {
    /// Detail displacement of the origin from the trend.
    offset: DVec2,
    /// Rotation of the midrib from +x, radians.
    angle: f64,
    /// Across-midrib scale (foreshortening; negative shows the back).
    width: f64,
    /// Midrib bend: offset across the midrib per squared leaf length from the origin.
    bend: f64,
    /// Overall scale (depth).
    scale: f64,
}

impl Pose {
    const FLAT: Pose = Pose {
        offset: DVec2::ZERO,
        angle: 0.0,
        width: 1.0,
        bend: 0.0,
        scale: 1.0,
    };
}

/// Sums of incommensurate sines with seeded phases: irregular but smooth and reproducible.
struct Chaos {
    terms: [(f64, f64, f64); 3],
    spin: [(f64, f64, f64); 2],
}

impl Chaos {
    fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut term = |amp: f64| (amp, rng.random_range(0.55..1.6), rng.random_range(0.0..TAU));
        let terms = [term(0.6), term(0.3), term(0.2)];
        let spin = [term(1.2), term(0.9)];
        Self { terms, spin }
    }

    /// Lateral detail (in amplitudes) and midrib angle at `t`.
    fn at(&self, t: f64, period: f64) -> (f64, f64) {
        let w = TAU / period;
        let x = self.terms.iter().map(|(a, f, p)| a * (w * f * t + p).sin()).sum();
        let angle = self
            .spin
            .iter()
            .map(|(a, f, p)| a * (0.7 * w * f * t + p).sin())
            .sum::<f64>()
            * PI
            / 2.0;
        (x, angle)
    }
}

/// A simple ovate leaf drawn in the canonical frame: origin one third along the midrib, midrib along +x, unit
/// midrib length.
pub(crate) struct LeafOutline {
    pub(crate) parts: Parts,
    pub(crate) rest: Vec<DVec2>,
}

impl LeafOutline {
    const STALK: usize = 3;
    const MIDRIB: usize = 7;
    const MARGIN_SIDE: usize = 8;

    pub(crate) fn standard() -> Self {
        let o = ORIGIN_FRACTION;
        let mut pts = Vec::new();
        for k in 0..Self::STALK {
            // Stalk from its free end to the base, slightly curved.
            let u = -0.25 * (1.0 - k as f64 / Self::STALK as f64);
            pts.push(DVec2::new(u - o, -0.3 * u * u));
        }
        for k in 0..Self::MIDRIB {
            pts.push(DVec2::new(k as f64 / (Self::MIDRIB - 1) as f64 - o, 0.0));
        }
        let width = |u: f64| 0.24 * (PI * u).sin().powf(0.8) * (1.0 + 0.5 * (1.0 - u));
        for k in 1..=Self::MARGIN_SIDE {
            let u = k as f64 / (Self::MARGIN_SIDE + 1) as f64;
            pts.push(DVec2::new(u - o, width(u)));
        }
        for k in (1..=Self::MARGIN_SIDE).rev() {
            let u = k as f64 / (Self::MARGIN_SIDE + 1) as f64;
            pts.push(DVec2::new(u - o, -width(u)));
        }
        let m0 = Self::STALK + Self::MIDRIB;
        let parts = Parts {
            stalk: (0, Self::STALK),
            midrib: (Self::STALK, m0),
            margin: (m0, m0 + 2 * Self::MARGIN_SIDE),
        };
        Self { parts, rest: pts }
    }

    /// The rest shape bent, foreshortened, scaled, rotated and placed with its origin at `at`.
    fn posed(&self, pose: &Pose, at: DVec2) -> Vec<DVec2> {
        let rot = DVec2::from_angle(pose.angle);
        self.rest
            .iter()
            .map(|q| {
                let local = DVec2::new(q.x, q.y * pose.width + pose.bend * q.x * q.x);
                at + rot.rotate(local * pose.scale)
            })
            .collect()
    }
}

/// RMS distance, in leaf lengths, between the trend `op` extracts from a sketch clip and the drift the sketch was
/// built on: the measure the default operator was chosen by.
pub fn score_on_sketch(sketch: &Sketch, op: crate::trend::TrendOperator) -> f64 {
    let built = sketch.build();
    let origins = built.clip.origins();
    let period = crate::trend::dominant_period(&origins).unwrap_or(sketch.period * sketch.fps);
    let trend = op.extract(&origins, period);
    let sum: f64 = trend
        .iter()
        .zip(&built.true_trend)
        .map(|(a, b)| a.distance_squared(*b))
        .sum();
    (sum / trend.len() as f64).sqrt() / built.clip.leaf_length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sketches_are_valid_and_origin_follows_the_built_path() {
        for kind in DetailKind::ALL {
            let s = Sketch::of_kind(kind).build();
            s.clip.validate().unwrap();
            assert!((s.clip.leaf_length() - 1.0).abs() < 1e-12);
            assert_eq!(s.clip.frame_count(), 421);
            // The origin sits on the unbent midrib point, so bending moves it only slightly.
            let origins = s.clip.origins();
            let sketch = Sketch::of_kind(kind);
            let chaos = Chaos::new(sketch.seed);
            for (f, o) in origins.iter().enumerate() {
                let t = f as f64 / sketch.fps;
                let built = s.true_trend[f] + sketch.pose(t, &chaos).offset;
                assert!(o.distance(built) < 0.05, "{kind:?} frame {f}: {o} vs {built}");
            }
        }
    }
}
