//! The analysis chart (`leafsong analyze AUDIO --plot out.png`): four tracks over time, top to bottom:
//!
//! 1. the waveform (grey: the range of each column);
//! 2. the onset envelope (dark) with the onsets (red, full height);
//! 3. the beats (blue, 60% of the track) and the downbeats (dark blue, full height, thicker);
//! 4. the tempo curve (green) on a fixed 40-220 BPM scale with guides every 20 BPM (120 darker), and the tempo
//!    implied by successive beats (grey).
//!
//! Faint vertical guides mark round times (1, 2, 5, 10, 20, 30 or 60 s apart). Drawn with [`crate::plot`].

use glam::DVec2;
use tiny_skia::Pixmap;

use crate::audio::MusicAnalysis;
use crate::plot::{self, Line, Panel};

/// Chart size in pixels.
const WIDTH: u32 = 1600;
const HEIGHT: u32 = 900;
/// Data box: x in [0, SPAN_X], four tracks of TRACK_H with GAP between, stacked in y.
const SPAN_X: f64 = 16.0;
const TRACK_H: f64 = 2.0;
const GAP: f64 = 0.3;
/// Columns the long series are reduced to.
const COLUMNS: usize = 1500;
/// Tempo scale of the bottom track.
const BPM_LO: f64 = 40.0;
const BPM_HI: f64 = 220.0;

const WAVE: [u8; 4] = [110, 110, 110, 255];
const ENVELOPE: [u8; 4] = [40, 40, 40, 255];
const ONSET: [u8; 4] = [220, 60, 50, 150];
const BEAT: [u8; 4] = [40, 80, 200, 255];
const DOWNBEAT: [u8; 4] = [10, 20, 110, 255];
const TEMPO: [u8; 4] = [30, 140, 60, 255];
const BEAT_TEMPO: [u8; 4] = [150, 150, 150, 255];
const GUIDE: [u8; 4] = [200, 196, 186, 255];
const GUIDE_STRONG: [u8; 4] = [160, 156, 146, 255];
const INVISIBLE: [u8; 4] = [0, 0, 0, 0];

/// Bottom of track `k` (0 = the top track).
fn track_y(k: usize) -> f64 {
    (3 - k) as f64 * (TRACK_H + GAP)
}

/// Renders the chart of an analysis.
pub fn render(a: &MusicAnalysis) -> Pixmap {
    let duration = a.duration.max(a.hop);
    let x = |t: f64| (t / duration).clamp(0.0, 1.0) * SPAN_X;
    let top = track_y(0) + TRACK_H;
    let mut panel = Panel::default();
    // Fixes the data box, so the mapping does not depend on the data.
    panel.lines.push(Line {
        points: vec![DVec2::new(0.0, 0.0), DVec2::new(SPAN_X, top)],
        color: INVISIBLE,
        width: 0.1,
    });
    let step = [1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0]
        .into_iter()
        .find(|s| duration / s <= 20.0)
        .unwrap_or(120.0);
    let mut t = step;
    while t < duration {
        panel.lines.push(vline(x(t), 0.0, top, GUIDE, 1.0));
        t += step;
    }

    // 1. Waveform: a zigzag through each column's minimum and maximum.
    let (y0, h) = (track_y(0), TRACK_H);
    let w = &a.waveform;
    let peak = w.min.iter().chain(&w.max).fold(0.0f32, |m, v| m.max(v.abs())).max(1e-9) as f64;
    let mut zigzag = Vec::new();
    for range in columns(w.min.len().min(w.max.len())) {
        let cx = x((range.start as f64 + 0.5 * range.len() as f64) / w.rate);
        let lo = w.min[range.clone()].iter().cloned().fold(f32::INFINITY, f32::min) as f64;
        let hi = w.max[range].iter().cloned().fold(f32::NEG_INFINITY, f32::max) as f64;
        zigzag.push(DVec2::new(cx, y0 + h * (0.5 + 0.5 * lo / peak)));
        zigzag.push(DVec2::new(cx, y0 + h * (0.5 + 0.5 * hi / peak)));
    }
    push_line(&mut panel, zigzag, WAVE, 1.0);

    // 2. Onset envelope (each column's maximum), scaled to its largest value, with the onsets.
    let y0 = track_y(1);
    for o in &a.onsets {
        panel.lines.push(vline(x(o.time), y0, y0 + TRACK_H, ONSET, 1.0));
    }
    let env = &a.onset_envelope;
    let env_peak = env.iter().cloned().fold(0.0f32, f32::max).max(1e-9) as f64;
    let points = columns(env.len())
        .into_iter()
        .map(|range| {
            let t = range.start as f64 * a.hop;
            let v = env[range].iter().cloned().fold(0.0f32, f32::max) as f64;
            DVec2::new(x(t), y0 + TRACK_H * v / env_peak)
        })
        .collect();
    push_line(&mut panel, points, ENVELOPE, 1.2);

    // 3. Beats and downbeats.
    let y0 = track_y(2);
    for b in &a.beats {
        if a.downbeats.binary_search_by(|d| d.total_cmp(b)).is_ok() {
            panel.lines.push(vline(x(*b), y0, y0 + TRACK_H, DOWNBEAT, 3.0));
        } else {
            panel.lines.push(vline(x(*b), y0, y0 + 0.6 * TRACK_H, BEAT, 1.5));
        }
    }

    // 4. Tempo: guides, the beat-to-beat tempo, the tempo curve.
    let y0 = track_y(3);
    let y = |bpm: f64| y0 + TRACK_H * ((bpm - BPM_LO) / (BPM_HI - BPM_LO)).clamp(0.0, 1.0);
    let mut bpm = 60.0;
    while bpm < BPM_HI {
        let color = if bpm == 120.0 { GUIDE_STRONG } else { GUIDE };
        panel.lines.push(Line {
            points: vec![DVec2::new(0.0, y(bpm)), DVec2::new(SPAN_X, y(bpm))],
            color,
            width: 1.0,
        });
        bpm += 20.0;
    }
    let beat_tempo = a
        .beats
        .windows(2)
        .filter(|p| p[1] > p[0])
        .map(|p| DVec2::new(x(0.5 * (p[0] + p[1])), y(60.0 / (p[1] - p[0]))))
        .collect();
    push_line(&mut panel, beat_tempo, BEAT_TEMPO, 1.0);
    let curve = a.tempo.iter().map(|p| DVec2::new(x(p.time), y(p.bpm))).collect();
    push_line(&mut panel, curve, TEMPO, 2.5);

    plot::render(&[panel], WIDTH, HEIGHT)
}

/// Index ranges splitting `n` values into at most [`COLUMNS`] runs.
fn columns(n: usize) -> Vec<std::ops::Range<usize>> {
    let cols = COLUMNS.min(n);
    (0..cols).map(|c| (c * n / cols)..((c + 1) * n / cols)).collect()
}

fn vline(x: f64, y0: f64, y1: f64, color: [u8; 4], width: f32) -> Line {
    Line {
        points: vec![DVec2::new(x, y0), DVec2::new(x, y1)],
        color,
        width,
    }
}

/// Adds a polyline if it has at least two points (a single point draws nothing).
fn push_line(panel: &mut Panel, points: Vec<DVec2>, color: [u8; 4], width: f32) {
    if points.len() >= 2 {
        panel.lines.push(Line { points, color, width });
    }
}
