//! Draws the built-in leaf species into `assets/leaves/*.ron` (run from the repository root:
//! `cargo run --example make_leaves`). Each drawing: stalk (free end to base), midrib (base to tip), margin (one
//! side base to tip, the other back), then vein polylines.

use std::f64::consts::PI;

use glam::DVec2;
use leafsong::example::Parts;
use leafsong::leaf::LeafDrawing;

/// Half-widths of the two sides along the midrib, u in (0, 1).
struct Pinnate {
    name: &'static str,
    stalk: f64,
    upper: fn(f64) -> f64,
    lower: fn(f64) -> f64,
    per_side: usize,
    veins: usize,
    color: (u8, u8, u8),
}

fn stalk_points(len: f64, bend: f64) -> Vec<DVec2> {
    (0..4)
        .map(|k| {
            let t = 1.0 - k as f64 / 4.0;
            DVec2::new(-len * t, -bend * t * t)
        })
        .collect()
}

fn midrib_points(tip: DVec2) -> Vec<DVec2> {
    (0..7).map(|k| tip * (k as f64 / 6.0)).collect()
}

fn pinnate(s: &Pinnate) -> LeafDrawing {
    let mut pts = stalk_points(s.stalk, 0.04);
    let st = pts.len();
    pts.extend(midrib_points(DVec2::X));
    let m0 = pts.len();
    for k in 1..=s.per_side {
        let u = k as f64 / (s.per_side + 1) as f64;
        pts.push(DVec2::new(u, (s.upper)(u)));
    }
    for k in (1..=s.per_side).rev() {
        let u = k as f64 / (s.per_side + 1) as f64;
        pts.push(DVec2::new(u, -(s.lower)(u)));
    }
    let m1 = pts.len();
    let mut veins = Vec::new();
    for k in 1..=s.veins {
        let u = 0.08 + 0.8 * k as f64 / (s.veins + 1) as f64;
        for (side, w) in [(1.0, (s.upper)(u + 0.12)), (-1.0, (s.lower)(u + 0.12))] {
            let a = pts.len();
            pts.push(DVec2::new(u, 0.0));
            pts.push(DVec2::new(u + 0.07, side * 0.5 * w));
            pts.push(DVec2::new(u + 0.12, side * 0.85 * w));
            veins.push((a, pts.len()));
        }
    }
    LeafDrawing {
        name: s.name.into(),
        parts: Parts {
            stalk: (0, st),
            midrib: (st, m0),
            margin: (m0, m1),
        },
        points: pts,
        veins,
        color: s.color,
    }
}

/// A leaf whose margin is given in polar form around its base: r(phi) for phi from `spread` (one side) through 0
/// (the tip) to -`spread`.
fn palmate(
    name: &str,
    stalk: f64,
    spread: f64,
    per_side: usize,
    r: fn(f64) -> f64,
    vein_angles: &[f64],
    color: (u8, u8, u8),
) -> LeafDrawing {
    let mut pts = stalk_points(stalk, 0.06);
    let st = pts.len();
    pts.extend(midrib_points(DVec2::new(r(0.0), 0.0)));
    let m0 = pts.len();
    let polar = |phi: f64| DVec2::new(phi.cos(), phi.sin()) * r(phi);
    for k in 0..per_side {
        let phi = spread * (1.0 - k as f64 / per_side as f64);
        pts.push(polar(phi));
    }
    for k in 1..=per_side {
        let phi = -spread * k as f64 / per_side as f64;
        pts.push(polar(phi));
    }
    let m1 = pts.len();
    let mut veins = Vec::new();
    for &phi in vein_angles {
        let a = pts.len();
        for t in [0.05, 0.5, 0.9] {
            pts.push(polar(phi) * t);
        }
        veins.push((a, pts.len()));
    }
    LeafDrawing {
        name: name.into(),
        parts: Parts {
            stalk: (0, st),
            midrib: (st, m0),
            margin: (m0, m1),
        },
        points: pts,
        veins,
        color,
    }
}

fn serrate(u: f64, teeth: f64, depth: f64) -> f64 {
    1.0 - depth * (teeth * u).fract()
}

fn main() {
    let leaves = vec![
        palmate(
            "maple",
            0.55,
            2.6,
            30,
            |phi| {
                // Five pointed lobes at 0, +-0.85, +-1.7 rad, shrinking outward.
                let lobes = [(0.0, 1.0), (0.85, 0.85), (-0.85, 0.85), (1.7, 0.5), (-1.7, 0.5)];
                let l = lobes
                    .iter()
                    .map(|(c, len)| len * (1.0 - ((phi - c).abs() / 0.45)).max(0.0).powf(1.3))
                    .fold(0.0, f64::max);
                0.28 + 0.72 * l
            },
            &[0.85, -0.85, 1.7, -1.7],
            (214, 64, 30),
        ),
        palmate(
            "ginkgo",
            0.5,
            1.05,
            24,
            |phi| {
                // A fan with a notch at the tip; its straight sides run in from the base.
                let edge = if phi.abs() > 0.95 {
                    0.25 + 7.5 * (1.05 - phi.abs())
                } else {
                    1.0
                };
                edge.min(1.0) * (1.0 - 0.22 * (-(phi / 0.12).powi(2)).exp())
            },
            &[0.7, 0.35, -0.35, -0.7],
            (236, 190, 40),
        ),
        pinnate(&Pinnate {
            name: "oak",
            stalk: 0.12,
            per_side: 22,
            veins: 4,
            color: (150, 96, 40),
            upper: |u| 0.32 * (PI * u).sin().powf(0.6) * (0.55 + 0.45 * (PI * (4.5 * u + 0.25)).cos().abs()),
            lower: |u| 0.32 * (PI * u).sin().powf(0.6) * (0.55 + 0.45 * (PI * (4.5 * u + 0.25)).cos().abs()),
        }),
        pinnate(&Pinnate {
            name: "birch",
            stalk: 0.25,
            per_side: 20,
            veins: 5,
            color: (226, 178, 48),
            upper: |u| 0.36 * (1.0 - u).powf(0.8) * u.powf(0.35) * serrate(u, 14.0, 0.12),
            lower: |u| 0.36 * (1.0 - u).powf(0.8) * u.powf(0.35) * serrate(u, 14.0, 0.12),
        }),
        pinnate(&Pinnate {
            name: "willow",
            stalk: 0.06,
            per_side: 16,
            veins: 6,
            color: (170, 170, 60),
            upper: |u| 0.1 * (PI * u).sin().powf(0.9),
            lower: |u| 0.1 * (PI * u).sin().powf(0.9),
        }),
        pinnate(&Pinnate {
            name: "elm",
            stalk: 0.08,
            per_side: 22,
            veins: 6,
            color: (190, 120, 36),
            // Asymmetric base: one side starts further up the midrib. Doubly serrate.
            upper: |u| 0.3 * (PI * u).sin().powf(0.7) * serrate(u, 11.0, 0.1) * serrate(u, 22.0, 0.05),
            lower: |u| 0.3 * (PI * ((u - 0.08).max(0.0) / 0.92)).sin().powf(0.7) * serrate(u, 11.0, 0.1),
        }),
    ];
    for leaf in leaves {
        leaf.validate().unwrap_or_else(|e| panic!("{}: {e}", leaf.name));
        let path = std::path::PathBuf::from(format!("assets/leaves/{}.ron", leaf.name));
        leaf.save(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        println!(
            "wrote {} ({} points, {} veins)",
            path.display(),
            leaf.points.len(),
            leaf.veins.len()
        );
    }
}
