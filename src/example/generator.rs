//! The example library's generator: physically based falls (the APW 2005 plate for flutter, tumble and chaotic; a
//! helical descent for spiral; a gentle sway for none) turned into drawn leaves by a 3D leaf projected onto the
//! picture plane, then stylized the way animators do (exaggeration, squash and stretch, holds, anticipation).

use std::f64::consts::TAU;

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use super::clip::{DetailKind, ExampleClip};
use super::physics::{Plate, PlateState};
use super::sketch::LeafOutline;
use crate::trend::TrendOperator;
use crate::trend::dominant_period;

/// Where the motion comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// The APW 2005 plate at moment of inertia `inertia`, released at angle `theta0`.
    Plate {
        /// I*.
        inertia: f64,
        /// Release angle, radians.
        theta0: f64,
    },
    /// A helix about the vertical: `radius` leaf lengths, one turn per `period` seconds, descending `descent`
    /// leaf lengths per second, the leaf banked by `bank` radians toward the axis.
    Helix {
        /// Radius.
        radius: f64,
        /// Seconds per turn.
        period: f64,
        /// Descent speed.
        descent: f64,
        /// Bank angle.
        bank: f64,
    },
    /// A pure trend with a gentle sway: `amplitude` leaf lengths over `period` seconds, `descent` per second.
    Sway {
        /// Sway half-width.
        amplitude: f64,
        /// Sway period.
        period: f64,
        /// Descent speed.
        descent: f64,
    },
}

/// Animator's stylization, each 0 for none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Style {
    /// Lateral swing scaled about the trend by 1 + exaggeration.
    pub exaggeration: f64,
    /// Squash at turning points and stretch at speed, area preserving (0.3 = up to 30%).
    pub squash: f64,
    /// Slow-down at turning points: the playback rate dips by this share there.
    pub hold: f64,
    /// A brief backward drift right after each hold, before the new swing (rate dips below zero).
    pub anticipation: f64,
}

/// How the 3D leaf is seen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Rotation about the vertical, radians.
    pub azimuth: f64,
    /// Tilt down onto the scene, radians.
    pub elevation: f64,
    /// Distance in leaf lengths (weak perspective: nearer is bigger).
    pub distance: f64,
}

/// A recipe for one library clip: everything that makes it, so `leafsong examples generate` reproduces it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// Clip name.
    pub name: String,
    /// Detail kind.
    pub kind: DetailKind,
    /// Length in seconds.
    pub seconds: f64,
    /// Frames per second.
    pub fps: f64,
    /// The motion.
    pub motion: Motion,
    /// Plate model time units per second of animation.
    pub time_scale: f64,
    /// Model time skipped before the clip starts (the release transient).
    pub warmup: f64,
    /// Midrib bend per unit angular velocity (plate) or constant (others).
    pub bend: f64,
    /// Curl across the leaf per unit |angular velocity|.
    pub curl: f64,
    /// The camera.
    pub camera: Camera,
    /// Stylization.
    pub style: Style,
}

/// Model time step of the plate integration (the model's own unit); small enough that the RK4 error is far below
/// a pixel over a clip.
const PLATE_STEP: f64 = 0.002;
/// Euler substeps per frame of the stylized time warp.
const WARP_SUBSTEPS: usize = 64;
/// Coordinates are stored with this many decimals (leaf lengths): the files stay small, and the value is the double
/// nearest the decimal, so it prints back exactly as written.
const STORE_DECIMALS: usize = 5;

fn quantize(x: f64) -> f64 {
    // Formatting and parsing are exact and deterministic: the same input always gives the same bits.
    format!("{x:.STORE_DECIMALS$}").parse().unwrap_or(x)
}

/// The pose of the 3D leaf in one instant: centre, chord direction, plate normal, angular velocity.
#[derive(Debug, Clone, Copy)]
struct Body {
    centre: DVec3,
    /// The point the camera's depth is measured from: on the axis of a helix, the centre itself otherwise, so only
    /// motion about the fall's own axis changes the apparent size (not the fall receding down a tilted view).
    axis: DVec3,
    chord: DVec3,
    normal: DVec3,
    omega: f64,
}

impl Recipe {
    /// Builds the clip.
    pub fn generate(&self) -> ExampleClip {
        let n = (self.seconds * self.fps).round() as usize + 1;
        let times = self.warped_times(n);
        let bodies: Vec<Body> = times.iter().map(|&t| self.body_at(t)).collect();
        let leaf = LeafOutline::standard();
        let mut frames: Vec<Vec<DVec2>> = bodies.iter().map(|b| self.project(&leaf.rest, b)).collect();
        self.stylize_space(&mut frames, &leaf);
        for f in frames.iter_mut() {
            for p in f.iter_mut() {
                *p = DVec2::new(quantize(p.x), quantize(p.y));
            }
        }
        ExampleClip {
            name: self.name.clone(),
            kind: self.kind,
            fps: self.fps,
            parts: leaf.parts,
            rest: leaf.rest,
            frames,
            accents: None,
            stretch: None,
        }
    }

    /// Motion time (seconds, before stylization) of each frame: t = k / fps warped by holds and anticipation at the
    /// turning points of the unstylized motion.
    fn warped_times(&self, n: usize) -> Vec<f64> {
        let base: Vec<f64> = (0..n).map(|k| k as f64 / self.fps).collect();
        let (hold, antic) = (self.style.hold, self.style.anticipation);
        if hold == 0.0 && antic == 0.0 {
            return base;
        }
        // Turning points: lateral velocity reversals of the unstylized centre, sampled finely.
        let fine = 8;
        let xs: Vec<f64> = (0..n * fine)
            .map(|k| self.body_at(k as f64 / (self.fps * fine as f64)).centre.x)
            .collect();
        let dt = 1.0 / (self.fps * fine as f64);
        let turns: Vec<f64> = xs
            .windows(3)
            .enumerate()
            .filter(|(_, w)| (w[1] - w[0]) * (w[2] - w[1]) < 0.0)
            .map(|(k, _)| (k + 1) as f64 * dt)
            .collect();
        let width = 0.12;
        let bump = |d: f64| (-(d / width).powi(2)).exp();
        let rate = |t: f64| {
            let mut r = 1.0;
            for &tk in &turns {
                r -= hold * bump(t - tk) + antic * bump(t - tk - 1.5 * width);
            }
            r.max(-0.5)
        };
        // Integrate dt_motion/dt = rate, then rescale so the clip covers the same motion time.
        let mut out = Vec::with_capacity(n);
        let mut t = 0.0;
        let h = 1.0 / (self.fps * WARP_SUBSTEPS as f64);
        for _ in 0..n {
            out.push(t);
            for _ in 0..WARP_SUBSTEPS {
                t += h * rate(t);
            }
        }
        out
    }

    /// The 3D leaf at motion time `t` seconds.
    fn body_at(&self, t: f64) -> Body {
        match self.motion {
            Motion::Plate { .. } => self.plate_body(t),
            Motion::Helix {
                radius,
                period,
                descent,
                bank,
            } => {
                let phi = TAU * t / period;
                let centre = DVec3::new(radius * phi.cos(), -descent * t, radius * phi.sin());
                let tangent = DVec3::new(-phi.sin(), 0.0, phi.cos());
                let inward = DVec3::new(-phi.cos(), 0.0, -phi.sin());
                // Chord along the path, tipped down a little; normal banked toward the axis.
                let glide = (descent * period / (TAU * radius)).atan();
                let chord = (tangent * glide.cos() - DVec3::Y * glide.sin()).normalize();
                let normal = (DVec3::Y * bank.cos() + inward * bank.sin())
                    .reject_from(chord)
                    .normalize();
                Body {
                    centre,
                    axis: DVec3::new(0.0, centre.y, 0.0),
                    chord,
                    normal,
                    omega: TAU / period * bank.sin(),
                }
            }
            Motion::Sway {
                amplitude,
                period,
                descent,
            } => {
                let phi = TAU * t / period;
                let angle = 0.25 * phi.cos();
                let centre = DVec3::new(amplitude * phi.sin() + 0.08 * t, -descent * t, 0.0);
                Body {
                    centre,
                    axis: centre,
                    chord: DVec3::new(angle.cos(), angle.sin(), 0.0),
                    normal: DVec3::new(-angle.sin(), angle.cos(), 0.0),
                    omega: -0.25 * TAU / period * phi.sin(),
                }
            }
        }
    }

    fn plate_body(&self, t: f64) -> Body {
        let Motion::Plate { inertia, theta0 } = self.motion else {
            unreachable!("plate_body is called for plate motions only")
        };
        // Integrate from release through the warm-up to the requested time. The trajectory is cached per recipe
        // call in `plate_track`; here we only interpolate it.
        let track = plate_track(inertia, theta0, self.warmup + self.time_scale * (self.seconds + 1.0));
        let tm = self.warmup + self.time_scale * t;
        let k = ((tm / PLATE_STEP).floor() as usize).min(track.len() - 2);
        let u = (tm / PLATE_STEP - k as f64).clamp(0.0, 1.0);
        let (a, b) = (&track[k], &track[k + 1]);
        let lerp = |x: f64, y: f64| x + (y - x) * u;
        let (x, y, theta, omega) = (
            lerp(a.x, b.x),
            lerp(a.y, b.y),
            lerp(a.theta, b.theta),
            lerp(a.omega, b.omega),
        );
        let start = &track[(self.warmup / PLATE_STEP) as usize];
        let centre = DVec3::new(x - start.x, y - start.y, 0.0);
        Body {
            centre,
            axis: centre,
            chord: DVec3::new(theta.cos(), theta.sin(), 0.0),
            normal: DVec3::new(-theta.sin(), theta.cos(), 0.0),
            omega: omega * self.time_scale,
        }
    }

    /// The flat leaf bent and curled on the body, seen by the camera.
    fn project(&self, rest: &[DVec2], b: &Body) -> Vec<DVec2> {
        let span = b.chord.cross(b.normal);
        let bend = self.bend * b.omega;
        let curl = self.curl * b.omega.abs();
        let view = DMat3::from_rotation_x(self.camera.elevation) * DMat3::from_rotation_y(self.camera.azimuth);
        let axis = view * b.axis;
        rest.iter()
            .map(|q| {
                let lift = bend * q.x * q.x + curl * q.y * q.y;
                let p = view * (b.centre + b.chord * q.x + span * q.y + b.normal * lift);
                // Weak perspective about the axis: the camera looks down -z from `distance` in front of it.
                let s = self.camera.distance / (self.camera.distance - (p.z - axis.z));
                axis.truncate() + (p.truncate() - axis.truncate()) * s
            })
            .collect()
    }

    /// Exaggeration and squash-and-stretch, applied to the projected frames.
    fn stylize_space(&self, frames: &mut [Vec<DVec2>], leaf: &LeafOutline) {
        let clip = |frames: &[Vec<DVec2>]| ExampleClip {
            name: String::new(),
            kind: self.kind,
            fps: self.fps,
            parts: leaf.parts,
            rest: leaf.rest.clone(),
            frames: frames.to_vec(),
            accents: None,
            stretch: None,
        };
        let origins = clip(frames).origins();
        let period = dominant_period(&origins).unwrap_or(self.fps);
        let trend = TrendOperator::default().extract(&origins, period);
        let e = self.style.exaggeration;
        let speeds: Vec<f64> = (0..origins.len())
            .map(|k| {
                let (a, b) = (origins[k.saturating_sub(1)], origins[(k + 1).min(origins.len() - 1)]);
                a.distance(b)
            })
            .collect();
        let mean_speed = speeds.iter().sum::<f64>() / speeds.len() as f64;
        for (k, f) in frames.iter_mut().enumerate() {
            let o = origins[k];
            let shift = DVec2::new(e * (o.x - trend[k].x), 0.0);
            let dir = {
                let (a, b) = (origins[k.saturating_sub(1)], origins[(k + 1).min(origins.len() - 1)]);
                (b - a).normalize_or(DVec2::NEG_Y)
            };
            // Stretch along the motion when fast, squash when slow (turning points); area preserved.
            let ratio = (speeds[k] / mean_speed.max(1e-12)).clamp(0.0, 2.0);
            let along = 1.0 + self.style.squash * (ratio - 1.0).clamp(-1.0, 1.0);
            for p in f.iter_mut() {
                let r = *p - o;
                let (a, c) = (r.dot(dir), r.perp_dot(dir));
                let r2 = dir * (a * along) - dir.perp() * (c / along);
                *p = o + shift + r2;
            }
        }
    }
}

/// The plate integrated from release for `duration` model time units.
fn plate_track(inertia: f64, theta0: f64, duration: f64) -> std::sync::Arc<Vec<PlateState>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    // Every frame of a clip asks for the same track; integrate it once.
    type Key = (u64, u64, u64);
    static CACHE: OnceLock<Mutex<HashMap<Key, Arc<Vec<PlateState>>>>> = OnceLock::new();
    let key = (inertia.to_bits(), theta0.to_bits(), duration.to_bits());
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return t.clone();
    }
    let steps = (duration / PLATE_STEP).ceil() as usize + 2;
    let track = Arc::new(Plate { inertia }.simulate(PlateState::released(theta0), PLATE_STEP, steps));
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key, track.clone());
    track
}

/// The library's recipes: two or more clips of every detail kind.
pub fn library() -> Vec<Recipe> {
    let cam = Camera {
        azimuth: 0.45,
        elevation: 0.5,
        distance: 14.0,
    };
    let plate = |name: &str, kind, inertia: f64, seconds, fps, time_scale, style| Recipe {
        name: name.into(),
        kind,
        seconds,
        fps,
        motion: Motion::Plate { inertia, theta0: 0.2 },
        time_scale,
        warmup: 120.0,
        bend: 0.04,
        curl: 0.05,
        camera: cam,
        style,
    };
    let none = Style::default();
    vec![
        plate("flutter_gentle", DetailKind::Flutter, 0.6, 14.0, 30.0, 4.0, none),
        plate(
            "flutter_swoop",
            DetailKind::Flutter,
            1.1,
            16.0,
            24.0,
            8.0,
            Style {
                exaggeration: 0.3,
                squash: 0.15,
                hold: 0.35,
                anticipation: 0.15,
            },
        ),
        plate("tumble_steady", DetailKind::Tumble, 1.35, 10.0, 30.0, 6.0, none),
        plate(
            "tumble_cartoon",
            DetailKind::Tumble,
            1.3,
            12.0,
            24.0,
            5.0,
            Style { squash: 0.25, ..none },
        ),
        plate("chaotic_gusty", DetailKind::Chaotic, 1.8, 16.0, 30.0, 5.0, none),
        plate(
            "chaotic_wild",
            DetailKind::Chaotic,
            2.4,
            14.0,
            24.0,
            6.0,
            Style {
                exaggeration: 0.2,
                ..none
            },
        ),
        Recipe {
            name: "spiral_slow".into(),
            kind: DetailKind::Spiral,
            seconds: 14.0,
            fps: 30.0,
            motion: Motion::Helix {
                radius: 1.6,
                period: 2.6,
                descent: 1.2,
                bank: 0.6,
            },
            time_scale: 1.0,
            warmup: 0.0,
            bend: 0.05,
            curl: 0.05,
            camera: Camera {
                azimuth: 0.0,
                elevation: 0.25,
                distance: 9.0,
            },
            style: none,
        },
        Recipe {
            name: "spiral_tight".into(),
            kind: DetailKind::Spiral,
            seconds: 12.0,
            fps: 24.0,
            motion: Motion::Helix {
                radius: 0.9,
                period: 1.7,
                descent: 1.6,
                bank: 0.9,
            },
            time_scale: 1.0,
            warmup: 0.0,
            bend: 0.05,
            curl: 0.08,
            camera: Camera {
                azimuth: 0.0,
                elevation: 0.3,
                distance: 7.0,
            },
            style: Style { hold: 0.2, ..none },
        },
        Recipe {
            name: "none_drift".into(),
            kind: DetailKind::None,
            seconds: 12.0,
            fps: 30.0,
            motion: Motion::Sway {
                amplitude: 0.12,
                period: 4.0,
                descent: 1.0,
            },
            time_scale: 1.0,
            warmup: 0.0,
            bend: 0.05,
            curl: 0.0,
            camera: cam,
            style: none,
        },
        Recipe {
            name: "none_float".into(),
            kind: DetailKind::None,
            seconds: 10.0,
            fps: 24.0,
            motion: Motion::Sway {
                amplitude: 0.2,
                period: 5.0,
                descent: 0.7,
            },
            time_scale: 1.0,
            warmup: 0.0,
            bend: 0.08,
            curl: 0.0,
            camera: cam,
            style: none,
        },
    ]
}
