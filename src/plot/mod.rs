//! Inspection plots: the paper's Figure 5 panels (T', D, T, and T's trend against D) rendered with tiny-skia, and the
//! music analysis chart ([`analysis`]).

pub mod analysis;

use std::path::Path;

use glam::DVec2;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::synth::{Plan, UnitLibrary};
use crate::trajectory::ArcPath;

/// Colour of the step numbers.
const LABEL: [u8; 4] = [20, 20, 20, 255];

/// Segments of a seven-segment digit, as (from, to) corners of a 1 x 2 cell: top, upper right, lower right,
/// bottom, lower left, upper left, middle (corners: 0 top left, 1 top right, 2 middle left, 3 middle right, 4
/// bottom left, 5 bottom right).
const SEGMENTS: [(usize, usize); 7] = [(0, 1), (1, 3), (3, 5), (4, 5), (2, 4), (0, 2), (2, 3)];
/// Which segments each digit lights, bit k for segment k.
const DIGITS: [u8; 10] = [
    0b0111111, 0b0000110, 0b1011011, 0b1001111, 0b1100110, 0b1101101, 0b1111101, 0b0000111, 0b1111111, 0b1101111,
];

/// `n` in seven-segment strokes `height` tall (data units), its lower left corner at `at`: a label that needs no
/// font.
pub fn number_strokes(n: usize, at: DVec2, height: f64) -> Vec<Vec<DVec2>> {
    let w = 0.5 * height;
    let corners = |x0: f64| {
        [
            DVec2::new(x0, height),
            DVec2::new(x0 + w, height),
            DVec2::new(x0, 0.5 * height),
            DVec2::new(x0 + w, 0.5 * height),
            DVec2::new(x0, 0.0),
            DVec2::new(x0 + w, 0.0),
        ]
    };
    let mut out = Vec::new();
    for (k, ch) in n.to_string().bytes().enumerate() {
        let c = corners(k as f64 * 1.5 * w);
        let lit = DIGITS[(ch - b'0') as usize];
        for (bit, &(a, b)) in SEGMENTS.iter().enumerate() {
            if lit & (1 << bit) != 0 {
                out.push(vec![at + c[a], at + c[b]]);
            }
        }
    }
    out
}

/// A polyline to draw.
#[derive(Debug, Clone)]
pub struct Line {
    /// Points in data units, y up.
    pub points: Vec<DVec2>,
    /// RGBA colour.
    pub color: [u8; 4],
    /// Stroke width in pixels.
    pub width: f32,
}

/// One panel: lines and filled shapes sharing one data-to-pixel mapping (equal aspect).
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Lines, drawn in order.
    pub lines: Vec<Line>,
    /// Filled polygons (leaf silhouettes), drawn under the lines.
    pub shapes: Vec<(Vec<DVec2>, [u8; 4])>,
}

const BACKGROUND: [u8; 4] = [250, 248, 242, 255];
const FRAME: [u8; 4] = [60, 60, 60, 255];
const GRID: [u8; 4] = [225, 222, 214, 255];
/// Colours of the units, alternating.
const UNIT_COLORS: [[u8; 4]; 2] = [[214, 96, 36, 255], [32, 120, 150, 255]];
const TREND: [u8; 4] = [200, 30, 60, 255];
const DRAWN: [u8; 4] = [40, 70, 200, 255];
const EXAMPLE: [u8; 4] = [90, 90, 90, 255];

fn paint(c: [u8; 4]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(c[0], c[1], c[2], c[3]));
    p.anti_alias = true;
    p
}

/// Renders panels side by side, `panel_w` x `h` pixels each.
pub fn render(panels: &[Panel], panel_w: u32, h: u32) -> Pixmap {
    let w = panel_w * panels.len().max(1) as u32;
    let mut pm = Pixmap::new(w, h).unwrap_or_else(|| panic!("plot size {w}x{h} is zero or too large"));
    pm.fill(Color::from_rgba8(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255));
    for (i, panel) in panels.iter().enumerate() {
        let x0 = i as f32 * panel_w as f32;
        draw_panel(&mut pm, panel, x0, panel_w as f32, h as f32);
    }
    pm
}

fn draw_panel(pm: &mut Pixmap, panel: &Panel, x0: f32, w: f32, h: f32) {
    let margin = 24.0f32;
    let pts = panel
        .lines
        .iter()
        .flat_map(|l| l.points.iter())
        .chain(panel.shapes.iter().flat_map(|s| s.0.iter()));
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in pts {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() {
        return;
    }
    let span = (hi - lo).max(DVec2::splat(1e-6));
    let scale = ((w - 2.0 * margin) as f64 / span.x).min((h - 2.0 * margin) as f64 / span.y);
    let center = (lo + hi) * 0.5;
    let to_px = |p: DVec2| -> (f32, f32) {
        let q = (p - center) * scale;
        (x0 + w / 2.0 + q.x as f32, h / 2.0 - q.y as f32)
    };
    // Grid at a round spacing in data units.
    let raw = span.max_element() / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut grid = PathBuilder::new();
    let mut gx = (lo.x / step).floor() * step;
    while gx <= hi.x + step {
        let (a, b) = (to_px(DVec2::new(gx, lo.y - step)), to_px(DVec2::new(gx, hi.y + step)));
        grid.move_to(a.0, a.1);
        grid.line_to(b.0, b.1);
        gx += step;
    }
    let mut gy = (lo.y / step).floor() * step;
    while gy <= hi.y + step {
        let (a, b) = (to_px(DVec2::new(lo.x - step, gy)), to_px(DVec2::new(hi.x + step, gy)));
        grid.move_to(a.0, a.1);
        grid.line_to(b.0, b.1);
        gy += step;
    }
    let clip = tiny_skia::Rect::from_xywh(x0 + 4.0, 4.0, w - 8.0, h - 8.0);
    let mask = clip.and_then(|r| {
        let mut m = tiny_skia::Mask::new(pm.width(), pm.height())?;
        m.fill_path(
            &PathBuilder::from_rect(r),
            FillRule::Winding,
            false,
            Transform::identity(),
        );
        Some(m)
    });
    if let Some(path) = grid.finish() {
        pm.stroke_path(
            &path,
            &paint(GRID),
            &Stroke {
                width: 1.0,
                ..Stroke::default()
            },
            Transform::identity(),
            mask.as_ref(),
        );
    }
    for (shape, color) in &panel.shapes {
        let mut pb = PathBuilder::new();
        for (k, p) in shape.iter().enumerate() {
            let (x, y) = to_px(*p);
            if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
        }
        pb.close();
        if let Some(path) = pb.finish() {
            pm.fill_path(
                &path,
                &paint(*color),
                FillRule::Winding,
                Transform::identity(),
                mask.as_ref(),
            );
        }
    }
    for line in &panel.lines {
        let mut pb = PathBuilder::new();
        for (k, p) in line.points.iter().enumerate() {
            let (x, y) = to_px(*p);
            if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width: line.width,
                line_join: tiny_skia::LineJoin::Round,
                ..Stroke::default()
            };
            pm.stroke_path(&path, &paint(line.color), &stroke, Transform::identity(), mask.as_ref());
        }
    }
    if let Some(r) = clip {
        let stroke = Stroke {
            width: 1.5,
            ..Stroke::default()
        };
        pm.stroke_path(
            &PathBuilder::from_rect(r),
            &paint(FRAME),
            &stroke,
            Transform::identity(),
            None,
        );
    }
}

/// The leaf outline of a drawn point list of the library's clip, placed at `at`, for silhouettes.
fn outline(lib: &UnitLibrary, points: &[DVec2], at: DVec2) -> Vec<DVec2> {
    crate::leaf::outline(&lib.clip.parts, points)
        .into_iter()
        .map(|q| q + at)
        .collect()
}

/// Figure 5 of the paper as four panels: the example trajectory T' (with its trend D' and leaf silhouettes), the
/// drawn trend D, the synthesized T (units in alternating colours, with silhouettes), and T's re-extracted trend
/// over D.
pub fn figure5(lib: &UnitLibrary, plan: &Plan, drawn: &ArcPath) -> Pixmap {
    let traj = &lib.trajectory;
    let fps = traj.fps;
    let leaf_every = (traj.period_frames / 4.0).round().max(1.0) as usize;

    let mut example = Panel::default();
    for (k, f) in (0..traj.frame_count()).step_by(leaf_every).enumerate() {
        let shade = if k % 2 == 0 {
            [120, 150, 90, 110]
        } else {
            [150, 120, 70, 110]
        };
        let rel: Vec<DVec2> = lib.clip.frames[f].iter().map(|p| *p - traj.origins[f]).collect();
        example.shapes.push((outline(lib, &rel, traj.origins[f]), shade));
    }
    for (k, unit) in traj.units.iter().enumerate() {
        let span = unit.span(traj.frame_count());
        let color = if unit.complete { UNIT_COLORS[k % 2] } else { EXAMPLE };
        example.lines.push(Line {
            points: traj.origins[span].to_vec(),
            color,
            width: 2.0,
        });
    }
    example.lines.push(Line {
        points: traj.trend.clone(),
        color: TREND,
        width: 2.0,
    });

    let drawn_panel = Panel {
        lines: vec![Line {
            points: drawn.points().to_vec(),
            color: DRAWN,
            width: 3.0,
        }],
        shapes: vec![],
    };

    let mut synth = Panel::default();
    let n = plan.frame_count(fps);
    for k in (0..n).step_by(leaf_every) {
        let t = Plan::frame_time(k, fps);
        let at = plan.origin_at(lib, t);
        synth
            .shapes
            .push((outline(lib, &plan.shape_at(lib, t), at), [120, 150, 90, 110]));
    }
    for (i, range) in plan.unit_frames(fps).into_iter().enumerate() {
        let end = (range.end + 1).min(n);
        let pts = (range.start..end)
            .map(|k| plan.origin_at(lib, Plan::frame_time(k, fps)))
            .collect();
        synth.lines.push(Line {
            points: pts,
            color: UNIT_COLORS[i % 2],
            width: 2.0,
        });
    }

    // Each unit numbered at its start with its step in the sequence (what `--pin STEP=UNIT` names).
    let size = 0.5 * lib.leaf_length();
    for (i, u) in plan.units.iter().enumerate() {
        for stroke in number_strokes(i, u.position + DVec2::new(0.4 * size, 0.4 * size), size) {
            synth.lines.push(Line {
                points: stroke,
                color: LABEL,
                width: 1.5,
            });
        }
    }

    let path = plan.sample(lib, fps);
    // Smoothed over one swing, as the metrics measure it; D is drawn wider so it shows where T's trend lies on it.
    let t_trend = traj.operator.extract(&path, lib.swing_frames);
    let compare = Panel {
        lines: vec![
            Line {
                points: path,
                color: [170, 170, 170, 255],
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
    render(&[example, drawn_panel, synth, compare], 420, 900)
}

/// Writes a pixmap as PNG, atomically.
pub fn save_png(pm: &Pixmap, path: &Path) -> std::io::Result<()> {
    let bytes = pm.encode_png().map_err(|e| std::io::Error::other(e.to_string()))?;
    crate::files::write_atomic(path, &bytes)
}

/// The panel of one drawn leaf in `points` laid out like `drawing`: filled outline, edge, stalk, midrib and veins.
pub fn leaf_panel(panel: &mut Panel, drawing: &crate::leaf::LeafDrawing, points: &[DVec2], fill: [u8; 4]) {
    let p = drawing.parts;
    let (r, g, b) = (fill[0] as f32, fill[1] as f32, fill[2] as f32);
    let dark = [(r * 0.55) as u8, (g * 0.55) as u8, (b * 0.55) as u8, 255];
    let mut edge = drawing.outline_of(points);
    edge.push(edge[0]);
    panel.shapes.push((drawing.outline_of(points), fill));
    panel.lines.push(Line {
        points: edge,
        color: dark,
        width: 1.5,
    });
    let mut stalk = points[p.stalk.0..p.stalk.1].to_vec();
    stalk.push(points[p.midrib.0]);
    panel.lines.push(Line {
        points: stalk,
        color: dark,
        width: 2.5,
    });
    panel.lines.push(Line {
        points: points[p.midrib.0..p.midrib.1].to_vec(),
        color: dark,
        width: 1.8,
    });
    for v in &drawing.veins {
        panel.lines.push(Line {
            points: points[v.0..v.1].to_vec(),
            color: dark,
            width: 1.0,
        });
    }
}

/// A contact sheet of leaf drawings, one panel each.
pub fn leaf_sheet(drawings: &[crate::leaf::LeafDrawing]) -> Pixmap {
    let panels: Vec<Panel> = drawings
        .iter()
        .map(|d| {
            let mut panel = Panel::default();
            let (r, g, b) = d.color;
            leaf_panel(&mut panel, d, &d.points, [r, g, b, 255]);
            panel
        })
        .collect();
    render(&panels, 300, 300)
}

/// The posture sheet: example frames above (key postures in red), the retargeted leaf's frames below, at `columns`
/// evenly spaced frames (every key frame among them).
pub fn posture_sheet(
    clip: &crate::example::ExampleClip,
    fit: &crate::posture::PostureFit,
    drawing: &crate::leaf::LeafDrawing,
    retarget: &crate::posture::Retarget,
    columns: usize,
) -> Pixmap {
    let n = clip.frame_count();
    let mut frames: Vec<usize> = (0..columns).map(|k| k * (n - 1) / (columns - 1).max(1)).collect();
    frames.extend(&fit.keys);
    frames.sort_unstable();
    frames.dedup();
    let leaf = clip.leaf_length();
    let example_layout = crate::leaf::LeafDrawing::of_clip(clip);
    let mut panel = Panel::default();
    let (r, g, b) = drawing.color;
    for (col, &f) in frames.iter().enumerate() {
        let at = DVec2::new(col as f64 * 1.6 * leaf, 0.0);
        let centred = crate::posture::fit::centred_frame(clip, f);
        let is_key = fit.keys.contains(&f);
        let fill = if is_key {
            [205, 60, 50, 255]
        } else {
            [140, 150, 130, 255]
        };
        let placed: Vec<DVec2> = centred.iter().map(|p| *p + at).collect();
        leaf_panel(&mut panel, &example_layout, &placed, fill);
        let pose: Vec<DVec2> = retarget
            .pose(&fit.frames[f])
            .iter()
            .map(|p| *p + at - DVec2::new(0.0, 1.8 * leaf))
            .collect();
        leaf_panel(&mut panel, drawing, &pose, [r, g, b, 255]);
    }
    let width = (110 * frames.len()) as u32;
    render(&[panel], width.max(400), 300)
}

/// A contact sheet of a clip: its frames along its path (every `every`-th frame as a leaf, the path of O(t) in grey).
pub fn clip_sheet(clip: &crate::example::ExampleClip, every: usize) -> Pixmap {
    let layout = crate::leaf::LeafDrawing::of_clip(clip);
    let mut panel = Panel::default();
    let origins = clip.origins();
    panel.lines.push(Line {
        points: origins.clone(),
        color: [150, 150, 150, 255],
        width: 1.0,
    });
    let mut sheet = Panel::default();
    for (k, f) in (0..clip.frame_count()).step_by(every.max(1)).enumerate() {
        let fill = if k % 2 == 0 {
            [200, 120, 50, 230]
        } else {
            [170, 90, 40, 230]
        };
        leaf_panel(&mut sheet, &layout, &clip.frames[f], fill);
    }
    panel.shapes.extend(sheet.shapes);
    panel.lines.extend(sheet.lines);
    let (lo, hi) = origins
        .iter()
        .fold((DVec2::splat(f64::MAX), DVec2::splat(f64::MIN)), |(a, b), p| {
            (a.min(*p), b.max(*p))
        });
    let aspect = ((hi.x - lo.x + 2.0) / (hi.y - lo.y + 2.0)).clamp(0.3, 3.0);
    let h = 900u32;
    render(&[panel], ((h as f64 * aspect) as u32).max(300), h)
}

/// The music sync chart: the beat grid (downbeats darker) above the leaf's lateral position x over time, with the
/// accents found in the output motion marked (green on a beat within `tolerance`, red off it). Times are music
/// seconds; the leaf starts at `start`.
pub fn sync_chart(
    lib: &UnitLibrary,
    plan: &Plan,
    rhythm: &crate::sync::Rhythm,
    start: f64,
    accents: &[f64],
    tolerance: f64,
) -> Pixmap {
    let (w, h) = (1400u32, 420u32);
    let mut pm = Pixmap::new(w, h).unwrap_or_else(|| panic!("plot size {w}x{h}"));
    pm.fill(Color::from_rgba8(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255));
    let (margin, grid_h) = (30.0f32, 70.0f32);
    let (t0, t1) = (start, start + plan.duration.max(1e-3));
    let tx = |t: f64| margin + ((t - t0) / (t1 - t0)) as f32 * (w as f32 - 2.0 * margin);
    let stroke = |width: f32| Stroke {
        width,
        ..Stroke::default()
    };
    let line = |pm: &mut Pixmap, a: (f32, f32), b: (f32, f32), c: [u8; 4], width: f32| {
        let mut pb = PathBuilder::new();
        pb.move_to(a.0, a.1);
        pb.line_to(b.0, b.1);
        if let Some(p) = pb.finish() {
            pm.stroke_path(&p, &paint(c), &stroke(width), Transform::identity(), None);
        }
    };
    // Beat grid.
    for (i, &b) in rhythm.beats.iter().enumerate() {
        if b < t0 || b > t1 {
            continue;
        }
        let down = rhythm.downbeats.binary_search(&i).is_ok();
        let (c, top) = if down {
            (FRAME, margin)
        } else {
            ([150, 150, 150, 255], margin + 25.0)
        };
        line(
            &mut pm,
            (tx(b), top),
            (tx(b), margin + grid_h),
            c,
            if down { 2.5 } else { 1.5 },
        );
        line(
            &mut pm,
            (tx(b), margin + grid_h + 10.0),
            (tx(b), h as f32 - margin),
            GRID,
            1.0,
        );
    }
    // Lateral position over time.
    let fps = 60.0;
    let n = plan.frame_count(fps);
    let xs: Vec<f64> = (0..n)
        .map(|k| plan.origin_at(lib, Plan::frame_time(k, fps)).x)
        .collect();
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (y0, y1) = (margin + grid_h + 20.0, h as f32 - margin);
    let ty = |x: f64| y1 - ((x - lo) / (hi - lo).max(1e-9)) as f32 * (y1 - y0);
    let mut pb = PathBuilder::new();
    for (k, &x) in xs.iter().enumerate() {
        let p = (tx(start + Plan::frame_time(k, fps)), ty(x));
        if k == 0 {
            pb.move_to(p.0, p.1);
        } else {
            pb.line_to(p.0, p.1);
        }
    }
    if let Some(p) = pb.finish() {
        pm.stroke_path(&p, &paint(DRAWN), &stroke(2.0), Transform::identity(), None);
    }
    // Accents.
    for &a in accents {
        let near = rhythm.beats.iter().map(|b| (b - a).abs()).fold(f64::INFINITY, f64::min);
        let c = if near <= tolerance { [40, 160, 60, 255] } else { TREND };
        let x = plan.origin_at(lib, a - start).x;
        if let Some(circle) = PathBuilder::from_circle(tx(a), ty(x), 5.0) {
            pm.fill_path(&circle, &paint(c), FillRule::Winding, Transform::identity(), None);
        }
        line(
            &mut pm,
            (tx(a), margin + grid_h - 12.0),
            (tx(a), margin + grid_h + 4.0),
            c,
            3.0,
        );
    }
    pm
}
