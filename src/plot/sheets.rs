//! Contact sheets of leaf silhouettes: the leaf drawings, posture sheets (an example's frames above, leaves posed
//! from it below) and a clip's frames along its path. Sheets carry a title and a caption per cell; the clip sheet,
//! whose positions mean something, has axes in leaf lengths.

use glam::DVec2;
use tiny_skia::{Pixmap, Rect};

use super::kit::axes::{Axes, BOTTOM, LEFT, plot_area};
use super::kit::legend::{self, Entry, Swatch};
use super::kit::text::{self, Align, Style};
use super::kit::{GRID, INK, LABEL, Line, Panel, SMALL, TITLE_BAND, canvas, segment, title};
use crate::example::ExampleClip;
use crate::leaf::LeafDrawing;
use crate::posture::{PostureFit, Retarget};

/// Fill of the example's key postures, and of its other frames.
const KEY: [u8; 4] = [205, 60, 50, 255];
const FRAME: [u8; 4] = [140, 150, 130, 255];
/// Caption marking a key column: dark red, apart from the key fill.
const KEY_TEXT: Style = Style {
    size: 13.0,
    color: [150, 30, 30, 255],
};
/// Fills of a clip's frames, alternating so neighbours can be told apart, and its origin path.
const CLIP_FILLS: [[u8; 4]; 2] = [[200, 120, 50, 230], [170, 90, 40, 230]];
const ORIGIN_PATH: [u8; 4] = [150, 150, 150, 255];

/// The panel of one drawn leaf in `points` laid out like `drawing`: filled outline, edge, stalk, midrib and veins.
pub fn leaf_panel(panel: &mut Panel, drawing: &LeafDrawing, points: &[DVec2], fill: [u8; 4]) {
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

/// Size of a leaf-sheet cell, and the caption band under it.
const LEAF_CELL: f32 = 300.0;
const CAPTION: f32 = 26.0;

/// A contact sheet of leaf drawings in a row, each in its own cell (scaled to fit it) with its name below.
pub fn leaf_sheet(drawings: &[LeafDrawing]) -> Pixmap {
    let n = drawings.len().max(1);
    let mut pm = canvas((LEAF_CELL * n as f32) as u32, (TITLE_BAND + LEAF_CELL + CAPTION) as u32);
    title(
        &mut pm,
        &format!("Leaf drawings: {}, each scaled to its cell", drawings.len()),
        12.0,
        0.0,
    );
    for (i, d) in drawings.iter().enumerate() {
        let x0 = i as f32 * LEAF_CELL;
        let Some(cell) = Rect::from_xywh(x0 + 6.0, TITLE_BAND, LEAF_CELL - 12.0, LEAF_CELL - 6.0) else {
            continue;
        };
        let mut panel = Panel::default();
        let (r, g, b) = d.color;
        leaf_panel(&mut panel, d, &d.points, [r, g, b, 255]);
        if let Some((lo, hi)) = panel.bounds() {
            let axes = Axes::equal_aspect(cell, lo, hi, 0.06);
            axes.draw(&mut pm, &panel);
            axes.frame(&mut pm);
        }
        let caption = format!("{} ({} points, {} veins)", d.name, d.points.len(), d.veins.len());
        text::draw(
            &mut pm,
            &caption,
            LABEL,
            (x0 + 0.5 * LEAF_CELL, cell.bottom() + 4.0),
            Align::Center,
            Align::Start,
        );
    }
    pm
}

/// Pixels of a posture-sheet cell, the row-label column left of the cells, and the caption band under them.
const POSE_CELL: f32 = 110.0;
const ROW_LABELS: f32 = 110.0;
const COLUMN_CAPTIONS: f32 = 46.0;
/// Cell size in leaf lengths of the example.
const POSE_SPACING: f64 = 2.2;

/// The posture sheet: example frames above (key postures in red), the retargeted leaf's frames below, at `columns`
/// evenly spaced frames (every key frame among them).
pub fn posture_sheet(
    clip: &ExampleClip,
    fit: &PostureFit,
    drawing: &LeafDrawing,
    retarget: &Retarget,
    columns: usize,
) -> Pixmap {
    let n = clip.frame_count();
    let mut frames: Vec<usize> = (0..columns)
        .map(|k| k * n.saturating_sub(1) / columns.saturating_sub(1).max(1))
        .collect();
    frames.extend(&fit.keys);
    frames.sort_unstable();
    frames.dedup();
    let name = format!(
        "Posture sheet: {} ({}), {} keys, posed onto {}",
        clip.name,
        clip.kind.name(),
        fit.keys.len(),
        drawing.name
    );
    posture_grid(&name, clip, fit, &[(drawing, retarget)], &frames)
}

/// A posture sheet of several leaves: the example's frames in the top row (key postures in red), then one row per
/// leaf posed from the example at the same frames, each at its drawn size; rows are labelled with their names and
/// columns with their frame numbers ("key" under key frames).
pub fn posture_grid(
    name: &str,
    clip: &ExampleClip,
    fit: &PostureFit,
    rows: &[(&LeafDrawing, &Retarget)],
    frames: &[usize],
) -> Pixmap {
    let (cols, nrows) = (frames.len().max(1), rows.len() + 1);
    let width = ROW_LABELS + POSE_CELL * cols as f32 + 10.0;
    let height = TITLE_BAND + POSE_CELL * nrows as f32 + COLUMN_CAPTIONS;
    let mut pm = canvas(width as u32, height as u32);
    title(&mut pm, name, 12.0, 0.0);
    // The legend shares the title band (above the cells), so the key colour only ever appears in the top row.
    let title_w = text::measure(name, super::kit::TITLE.size).0;
    let (r, g, b) = rows.first().map_or((0, 0, 0), |(d, _)| d.color);
    let leaf_name = rows
        .first()
        .map_or(String::new(), |(d, _)| format!("{} (posed)", d.name));
    let mut entries = vec![
        Entry::new("key posture", KEY, Swatch::Box),
        Entry::new("example frame", FRAME, Swatch::Box),
    ];
    if rows.len() == 1 {
        entries.push(Entry::new(&leaf_name, [r, g, b, 255], Swatch::Box));
    }
    legend::draw(
        &mut pm,
        &entries,
        12.0 + title_w + 40.0,
        0.5 * (TITLE_BAND - legend::ROW),
        width,
    );

    let leaf = clip.leaf_length();
    let cell = POSE_SPACING * leaf;
    let Some(area) = Rect::from_xywh(
        ROW_LABELS,
        TITLE_BAND,
        POSE_CELL * cols as f32,
        POSE_CELL * nrows as f32,
    ) else {
        return pm;
    };
    let axes = Axes::new(
        area,
        DVec2::new(0.0, -cell * nrows as f64),
        DVec2::new(cell * cols as f64, 0.0),
    );
    let centre = |col: usize, row: usize| DVec2::new((col as f64 + 0.5) * cell, -(row as f64 + 0.5) * cell);
    let example_layout = LeafDrawing::of_clip(clip);
    let mut panel = Panel::default();
    for (col, &f) in frames.iter().enumerate() {
        let Some(posture) = fit.frames.get(f) else {
            continue;
        };
        let fill = if fit.keys.contains(&f) { KEY } else { FRAME };
        let placed: Vec<DVec2> = crate::posture::fit::centred_frame(clip, f)
            .iter()
            .map(|p| *p + centre(col, 0))
            .collect();
        leaf_panel(&mut panel, &example_layout, &placed, fill);
        for (row, (d, t)) in rows.iter().enumerate() {
            let (r, g, b) = d.color;
            let pose: Vec<DVec2> = t.pose(posture).iter().map(|p| *p + centre(col, row + 1)).collect();
            leaf_panel(&mut panel, d, &pose, [r, g, b, 255]);
        }
    }
    // A rule between the example and the leaves posed from it.
    let rule = axes.y_px(-cell);
    segment(&mut pm, (area.left(), rule), (area.right(), rule), GRID, 1.0);
    axes.draw(&mut pm, &panel);

    let row_label = |pm: &mut Pixmap, row: usize, main: &str, sub: &str| {
        let y = axes.y_px(centre(0, row).y);
        text::draw(pm, main, LABEL, (ROW_LABELS - 8.0, y), Align::End, Align::End);
        text::draw(pm, sub, SMALL, (ROW_LABELS - 8.0, y + 2.0), Align::End, Align::Start);
    };
    row_label(&mut pm, 0, &clip.name, "example");
    for (row, (d, _)) in rows.iter().enumerate() {
        row_label(&mut pm, row + 1, &d.name, "posed");
    }
    let captions = area.bottom() + 4.0;
    for (col, &f) in frames.iter().enumerate() {
        let x = axes.x_px(centre(col, 0).x);
        text::draw(
            &mut pm,
            &format!("frame {f}"),
            SMALL,
            (x, captions),
            Align::Center,
            Align::Start,
        );
        if fit.keys.contains(&f) {
            text::draw(
                &mut pm,
                "key",
                KEY_TEXT,
                (x, captions + 18.0),
                Align::Center,
                Align::Start,
            );
        }
    }
    pm
}

/// Height of a clip sheet (tall enough that the leaves along a long fall stay large), and the header above its
/// plot area: title, then the subtitle and legend on one row.
const CLIP_HEIGHT: f32 = 1100.0;
const CLIP_HEAD: f32 = TITLE_BAND + legend::ROW + 6.0;

/// A contact sheet of a clip: every `every`-th frame as a leaf along the path of its origin O(t) (grey), labelled
/// with its frame number, with axes in leaf lengths.
pub fn clip_sheet(clip: &ExampleClip, every: usize) -> Pixmap {
    let every = every.max(1);
    let leaf = clip.leaf_length().max(1e-9);
    let layout = LeafDrawing::of_clip(clip);
    let mut panel = Panel::default();
    panel.push_line(clip.origins(), ORIGIN_PATH, 1.0);
    let drawn: Vec<usize> = (0..clip.frame_count()).step_by(every).collect();
    for (k, &f) in drawn.iter().enumerate() {
        leaf_panel(&mut panel, &layout, &clip.frames[f], CLIP_FILLS[k % 2]);
    }
    let panel = panel.scaled(1.0 / leaf);
    let (lo, hi) = panel.bounds().unwrap_or((DVec2::ZERO, DVec2::ONE));
    // As wide as the data's aspect asks for the plot area's height, within reason.
    let plot_h = (CLIP_HEIGHT - CLIP_HEAD - BOTTOM) as f64;
    let aspect = ((hi.x - lo.x) / (hi.y - lo.y).max(1e-9)).clamp(0.25, 3.0);
    let width = ((plot_h * aspect) as f32 + LEFT + 14.0).max(400.0);
    let mut pm = canvas(width as u32, CLIP_HEIGHT as u32);
    title(&mut pm, &format!("{} ({})", clip.name, clip.kind.name()), 12.0, 0.0);
    let sub = format!(
        "frames 0, {every}, {}, ... of {} at {} fps",
        2 * every,
        clip.frame_count(),
        clip.fps
    );
    let [_, _, sub_w, _] = text::draw(
        &mut pm,
        &sub,
        SMALL,
        (12.0, TITLE_BAND + 0.5 * legend::ROW),
        Align::Start,
        Align::Center,
    );
    let entries = [Entry::new("origin O(t)", ORIGIN_PATH, Swatch::Line)];
    legend::draw(&mut pm, &entries, 12.0 + sub_w + 16.0, TITLE_BAND, width);
    let Some(cell) = Rect::from_xywh(0.0, 0.0, width, CLIP_HEIGHT) else {
        return pm;
    };
    let axes = Axes::equal_aspect(plot_area(cell, CLIP_HEAD), lo, hi, 0.01);
    axes.underlay(&mut pm);
    axes.draw(&mut pm, &panel);
    // Frame numbers beside the origins, skipping any that would cover one already placed.
    let origins = clip.origins();
    let mut placed: Vec<[f32; 4]> = Vec::new();
    for &f in &drawn {
        let (x, y) = axes.to_px(origins[f] / leaf);
        let label = f.to_string();
        let (w, h) = text::measure(&label, SMALL.size);
        let bx = [x + 6.0, y - h - 2.0, w, h];
        let overlaps = placed.iter().any(|p| {
            bx[0] < p[0] + p[2] + 2.0 && p[0] < bx[0] + bx[2] + 2.0 && bx[1] < p[1] + p[3] && p[1] < bx[1] + bx[3]
        });
        if !overlaps {
            let number = Style {
                size: SMALL.size,
                color: INK,
            };
            placed.push(text::draw(
                &mut pm,
                &label,
                number,
                (bx[0], bx[1]),
                Align::Start,
                Align::Start,
            ));
        }
    }
    axes.decorate(&mut pm, "x (leaf lengths)", "y (leaf lengths)");
    pm
}
