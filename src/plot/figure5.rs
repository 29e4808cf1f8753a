//! Figure 5 of the paper: the example trajectory T' (with its trend D' and leaf silhouettes), the drawn trend D, the
//! synthesized T (units alternating in colour, numbered by step), and T's re-extracted trend over D; positions in
//! leaf lengths.

use glam::DVec2;
use tiny_skia::{Pixmap, Rect};

use super::kit::axes::{Axes, plot_area};
use super::kit::legend::{self, Entry, Swatch};
use super::kit::text::{self, Align, Style};
use super::kit::{INK, LABEL, Line, Panel, TITLE_BAND, canvas, title};
use crate::synth::{Plan, UnitLibrary};
use crate::trajectory::ArcPath;

/// Colours of the units, alternating so neighbours can be told apart.
const UNIT_COLORS: [[u8; 4]; 2] = [[214, 96, 36, 255], [32, 120, 150, 255]];
const TREND: [u8; 4] = [200, 30, 60, 255];
const DRAWN: [u8; 4] = [40, 70, 200, 255];
const INCOMPLETE: [u8; 4] = [90, 90, 90, 255];
const PATH: [u8; 4] = [170, 170, 170, 255];
const SILHOUETTES: [[u8; 4]; 2] = [[120, 150, 90, 110], [150, 120, 70, 110]];

/// Size of each panel in pixels, and the room above a panel's plot area for its title and two legend rows.
const PANEL_W: u32 = 420;
const HEIGHT: u32 = 900;
const PANEL_HEAD: f32 = 26.0 + 2.0 * legend::ROW + 10.0;

/// The leaf outline of a drawn point list of the library's clip, placed at `at`, for silhouettes.
fn outline(lib: &UnitLibrary, points: &[DVec2], at: DVec2) -> Vec<DVec2> {
    crate::leaf::outline(&lib.clip.parts, points)
        .into_iter()
        .map(|q| q + at)
        .collect()
}

/// The four panels of Figure 5 side by side, 1680 x 900 pixels.
pub fn figure5(lib: &UnitLibrary, plan: &Plan, drawn: &ArcPath) -> Pixmap {
    let traj = &lib.trajectory;
    let fps = traj.fps;
    let leaf = lib.leaf_length().max(1e-9);
    let leaf_every = (traj.period_frames / 4.0).round().max(1.0) as usize;

    let mut example = Panel::default();
    for (k, f) in (0..traj.frame_count()).step_by(leaf_every).enumerate() {
        let rel: Vec<DVec2> = lib.clip.frames[f].iter().map(|p| *p - traj.origins[f]).collect();
        example
            .shapes
            .push((outline(lib, &rel, traj.origins[f]), SILHOUETTES[k % 2]));
    }
    for (k, unit) in traj.units.iter().enumerate() {
        let span = unit.span(traj.frame_count());
        let color = if unit.complete { UNIT_COLORS[k % 2] } else { INCOMPLETE };
        example.push_line(traj.origins[span].to_vec(), color, 2.0);
    }
    example.push_line(traj.trend.clone(), TREND, 2.0);

    let mut drawn_panel = Panel::default();
    drawn_panel.push_line(drawn.points().to_vec(), DRAWN, 3.0);

    let mut synth = Panel::default();
    let n = plan.frame_count(fps);
    for k in (0..n).step_by(leaf_every) {
        let t = Plan::frame_time(k, fps);
        let at = plan.origin_at(lib, t);
        synth
            .shapes
            .push((outline(lib, &plan.shape_at(lib, t), at), SILHOUETTES[0]));
    }
    for (i, range) in plan.unit_frames(fps).into_iter().enumerate() {
        let end = (range.end + 1).min(n);
        let pts = (range.start..end)
            .map(|k| plan.origin_at(lib, Plan::frame_time(k, fps)))
            .collect();
        synth.push_line(pts, UNIT_COLORS[i % 2], 2.0);
    }

    let path = plan.sample(lib, fps);
    // Smoothed over one swing, as the metrics measure it; D is drawn wider so it shows where T's trend lies on it.
    let t_trend = traj.operator.extract(&path, lib.swing_frames);
    let compare = Panel {
        lines: vec![
            Line {
                points: path,
                color: PATH,
                width: 1.0,
            },
            Line {
                points: drawn.points().to_vec(),
                color: DRAWN,
                width: 6.0,
            },
            Line {
                points: t_trend,
                color: TREND,
                width: 2.0,
            },
        ],
        shapes: vec![],
    };

    let mut pm = canvas(4 * PANEL_W, HEIGHT);
    title(
        &mut pm,
        &format!(
            "Figure 5: {} ({} units in the example), a drawn trend, {} steps synthesized",
            lib.clip.name,
            traj.units.len(),
            plan.unit_count()
        ),
        12.0,
        0.0,
    );
    let alternating = |even: &'static str, odd: &'static str| {
        [
            Entry::new(even, UNIT_COLORS[0], Swatch::Line),
            Entry::new(odd, UNIT_COLORS[1], Swatch::Line),
        ]
    };
    let [unit_even, unit_odd] = alternating("units 0, 2, 4, ...", "units 1, 3, 5, ...");
    let [step_even, step_odd] = alternating("steps 0, 2, 4, ...", "steps 1, 3, 5, ...");
    let panels: [(&str, Panel, Vec<Entry>); 4] = [
        (
            "T': the example trajectory",
            example,
            vec![
                unit_even,
                unit_odd,
                Entry::new("incomplete unit", INCOMPLETE, Swatch::Line),
                Entry::new("trend D'", TREND, Swatch::Line),
            ],
        ),
        (
            "D: the drawn trend",
            drawn_panel,
            vec![Entry::new("drawn trend D", DRAWN, Swatch::Line)],
        ),
        ("T: synthesized, steps numbered", synth, vec![step_even, step_odd]),
        (
            "T's trend over D",
            compare,
            vec![
                Entry::new("T", PATH, Swatch::Line),
                Entry::new("D", DRAWN, Swatch::Line),
                Entry::new("trend of T", TREND, Swatch::Line),
            ],
        ),
    ];
    for (i, (name, panel, entries)) in panels.into_iter().enumerate() {
        let x0 = (i as u32 * PANEL_W) as f32;
        let Some(cell) = Rect::from_xywh(x0, TITLE_BAND, PANEL_W as f32, HEIGHT as f32 - TITLE_BAND) else {
            continue;
        };
        text::draw(
            &mut pm,
            name,
            LABEL,
            (x0 + 12.0, cell.top() + 2.0),
            Align::Start,
            Align::Start,
        );
        legend::draw(&mut pm, &entries, x0 + 12.0, cell.top() + 24.0, cell.right() - 8.0);
        let panel = panel.scaled(1.0 / leaf);
        let Some((lo, hi)) = panel.bounds() else {
            continue;
        };
        let axes = Axes::equal_aspect(plot_area(cell, PANEL_HEAD), lo, hi, 0.03);
        axes.underlay(&mut pm);
        axes.draw(&mut pm, &panel);
        if i == 2 {
            // Each unit numbered at its start with its step in the sequence (what `--pin STEP=UNIT` names).
            let number = Style { size: 12.0, color: INK };
            for step in 0..plan.unit_count() {
                let (x, y) = axes.to_px(plan.unit_start(lib, step) / leaf + DVec2::splat(0.2));
                text::draw(&mut pm, &step.to_string(), number, (x, y), Align::Start, Align::End);
            }
        }
        axes.decorate(&mut pm, "x (leaf lengths)", "y (leaf lengths)");
    }
    pm
}
