//! The analysis chart (`leafsong analyze AUDIO --plot out.png`): four tracks over one time axis, top to bottom:
//!
//! 1. the waveform (grey: the range of each column), relative to its peak;
//! 2. the onset envelope (dark), relative to its peak, with the onsets (red, full height);
//! 3. the beats (blue, 60% of the track) and the downbeats (dark blue, full height, thicker);
//! 4. the tempo curve (green) on a fixed 40-220 BPM scale (120 BPM marked), and the tempo implied by successive
//!    beats (grey).

use glam::DVec2;
use tiny_skia::{Pixmap, Rect};

use super::kit::axes::{Axes, LEFT, plot_area};
use super::kit::legend::{self, Entry, Swatch};
use super::kit::{Line, Panel, TITLE_BAND, Ticks, canvas, title};
use crate::audio::MusicAnalysis;

/// Chart size in pixels.
const WIDTH: u32 = 1600;
const HEIGHT: u32 = 900;
/// Pixels between tracks.
const GAP: f32 = 14.0;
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
const GUIDE_STRONG: [u8; 4] = [160, 156, 146, 255];

/// Renders the chart of an analysis, 1600 x 900 pixels.
pub fn render(a: &MusicAnalysis) -> Pixmap {
    let duration = a.duration.max(a.hop);
    let mut pm = canvas(WIDTH, HEIGHT);
    let tempo = a.tempo_bpm().map_or("no tempo".to_string(), |t| format!("{t:.0} BPM"));
    let meter = a.meter.map_or("no metre".to_string(), |m| format!("{m} metre"));
    title(
        &mut pm,
        &format!(
            "Music analysis: {duration:.1} s, {tempo}, {meter}, {} beats, {} onsets",
            a.beats.len(),
            a.onsets.len()
        ),
        12.0,
        0.0,
    );
    let entries = [
        Entry::new("waveform", WAVE, Swatch::Line),
        Entry::new("onset envelope", ENVELOPE, Swatch::Line),
        Entry::new("onset", ONSET, Swatch::Tick),
        Entry::new("beat", BEAT, Swatch::Tick),
        Entry::new("downbeat", DOWNBEAT, Swatch::Tick),
        Entry::new("tempo curve", TEMPO, Swatch::Line),
        Entry::new("tempo from successive beats", BEAT_TEMPO, Swatch::Line),
    ];
    let top = legend::draw(&mut pm, &entries, LEFT, TITLE_BAND, WIDTH as f32 - 14.0) + 8.0;
    let Some(all) = Rect::from_ltrb(0.0, top, WIDTH as f32, HEIGHT as f32) else {
        return pm;
    };
    let plot = plot_area(all, 0.0);
    let track_h = (plot.height() - 3.0 * GAP) / 4.0;
    let track = |k: usize, lo: f64, hi: f64| {
        let y = plot.top() + k as f32 * (track_h + GAP);
        let area = Rect::from_xywh(plot.left(), y, plot.width(), track_h).unwrap_or(plot);
        Axes::new(area, DVec2::new(0.0, lo), DVec2::new(duration, hi))
    };
    let tracks = [
        track(0, -1.0, 1.0),
        track(1, 0.0, 1.0),
        track(2, 0.0, 1.0),
        track(3, BPM_LO, BPM_HI),
    ];
    let time = tracks[3].x_ticks();
    let values = [
        Some(Ticks::nice(-1.0, 1.0, 2)),
        Some(Ticks::nice(0.0, 1.0, 2)),
        None,
        Some(Ticks::nice(BPM_LO, BPM_HI, 4)),
    ];
    let mut panels: [Panel; 4] = Default::default();

    // 1. Waveform: a zigzag through each column's minimum and maximum.
    let w = &a.waveform;
    let peak = w.min.iter().chain(&w.max).fold(0.0f32, |m, v| m.max(v.abs())).max(1e-9) as f64;
    let mut zigzag = Vec::new();
    for range in columns(w.min.len().min(w.max.len())) {
        let t = (range.start as f64 + 0.5 * range.len() as f64) / w.rate;
        let lo = w.min[range.clone()].iter().cloned().fold(f32::INFINITY, f32::min) as f64;
        let hi = w.max[range].iter().cloned().fold(f32::NEG_INFINITY, f32::max) as f64;
        zigzag.push(DVec2::new(t, lo / peak));
        zigzag.push(DVec2::new(t, hi / peak));
    }
    panels[0].push_line(zigzag, WAVE, 1.0);

    // 2. Onset envelope (each column's maximum), scaled to its largest value, with the onsets.
    for o in &a.onsets {
        panels[1].lines.push(vline(o.time, 0.0, 1.0, ONSET, 1.0));
    }
    let env = &a.onset_envelope;
    let env_peak = env.iter().cloned().fold(0.0f32, f32::max).max(1e-9) as f64;
    let points = columns(env.len())
        .into_iter()
        .map(|range| {
            let t = range.start as f64 * a.hop;
            let v = env[range].iter().cloned().fold(0.0f32, f32::max) as f64;
            DVec2::new(t, v / env_peak)
        })
        .collect();
    panels[1].push_line(points, ENVELOPE, 1.2);

    // 3. Beats and downbeats.
    for b in &a.beats {
        if a.downbeats.binary_search_by(|d| d.total_cmp(b)).is_ok() {
            panels[2].lines.push(vline(*b, 0.0, 1.0, DOWNBEAT, 3.0));
        } else {
            panels[2].lines.push(vline(*b, 0.0, 0.6, BEAT, 1.5));
        }
    }

    // 4. Tempo: 120 BPM (two beats a second) marked, the beat-to-beat tempo, the tempo curve.
    let clamp = |bpm: f64| bpm.clamp(BPM_LO, BPM_HI);
    panels[3].push_line(
        vec![DVec2::new(0.0, 120.0), DVec2::new(duration, 120.0)],
        GUIDE_STRONG,
        1.0,
    );
    let beat_tempo = a
        .beats
        .windows(2)
        .filter(|p| p[1] > p[0])
        .map(|p| DVec2::new(0.5 * (p[0] + p[1]), clamp(60.0 / (p[1] - p[0]))))
        .collect();
    panels[3].push_line(beat_tempo, BEAT_TEMPO, 1.0);
    let curve = a.tempo.iter().map(|p| DVec2::new(p.time, clamp(p.bpm))).collect();
    panels[3].push_line(curve, TEMPO, 2.5);

    let labels = ["waveform", "onset strength", "beats", "tempo (BPM)"];
    for (k, axes) in tracks.iter().enumerate() {
        axes.grid(&mut pm, Some(&time), values[k].as_ref());
        axes.draw(&mut pm, &panels[k]);
        axes.frame(&mut pm);
        axes.y_axis(&mut pm, &values[k].clone().unwrap_or_default(), labels[k]);
        if k == 3 {
            axes.x_axis(&mut pm, &time, "time (s)");
        }
    }
    pm
}

/// Index ranges splitting `n` values into at most [`COLUMNS`] runs.
fn columns(n: usize) -> Vec<std::ops::Range<usize>> {
    let cols = COLUMNS.min(n);
    (0..cols).map(|c| (c * n / cols)..((c + 1) * n / cols)).collect()
}

fn vline(t: f64, y0: f64, y1: f64, color: [u8; 4], width: f32) -> Line {
    Line {
        points: vec![DVec2::new(t, y0), DVec2::new(t, y1)],
        color,
        width,
    }
}
