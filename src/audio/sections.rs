//! Song sections (intro, verse, chorus, break, outro) from the analysis curves: where the music changes character,
//! found by audio novelty (Foote, "Automatic audio segmentation using a measure of audio novelty", ICME 2000) on
//! loudness, band levels and onset density, and labelled by their intensity (loudness, brightness, onsets).
//!
//! 1. Features: every [`SectionParams::window_s`] seconds, the window's loudness (dB of its mean RMS), its four
//!    band levels and its mean onset strength; each dimension standardised over the song (z-scores), so each
//!    counts alike.
//! 2. Self-similarity S(i, j) = exp(-|f_i - f_j|^2 / (2 d)), d the feature count (a Gaussian similarity: 1 for
//!    equal windows).
//! 3. Novelty N(i) = sum over a, b of K(a, b) S(i + a, i + b), K Foote's Gaussian-tapered checkerboard kernel
//!    (+ where a and b lie on the same side of i, - across), half-width [`SectionParams::kernel_s`]; divided by the
//!    kernel weight that falls inside the song, so N is in -1..1 and a change between two internally alike,
//!    mutually unlike stretches scores near 1.
//! 4. Boundaries: peaks of N above [`SectionParams::threshold`], at least [`SectionParams::min_gap_s`] apart,
//!    snapped to the nearest downbeat (or beat) within [`SectionParams::snap_s`]; and both edges of every silence
//!    (a break) of [`SectionParams::min_break_s`] or more inside the song.
//! 5. Energy: a section's mean RMS over the loudest section's (0..1). Intensity: the mean of its windows'
//!    standardised features. Labels: a silence is a `break`; the other sections' intensities are split into levels
//!    (see `labels`): the top level is `chorus`, the middle `verse`, the quiet level `intro` when first, `outro`
//!    when last, a `break` below [`QUIET_ENERGY`] and else `verse`.
//!
//! Pure: the same analysis gives the same sections. `docs/audio.md` has the measured boundary F-measure.

use serde::{Deserialize, Serialize};

use super::MusicAnalysis;

/// Least difference between the mean intensities (z-score units) of two neighbouring label levels for the split to
/// stand: half a standard deviation of the song's window features.
pub const CLASS_GAP: f64 = 0.5;
/// A section (not first or last) below this share is a breakdown, labelled `break`.
pub const QUIET_ENERGY: f64 = 0.3;

/// What a section is, by its loudness and place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SectionLabel {
    /// A quieter opening.
    Intro,
    /// A middle-loud section.
    Verse,
    /// A loud section.
    Chorus,
    /// Silence, or a quiet section inside the song.
    Break,
    /// A quieter ending.
    Outro,
}

impl SectionLabel {
    /// The label as `analyze --json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            SectionLabel::Intro => "intro",
            SectionLabel::Verse => "verse",
            SectionLabel::Chorus => "chorus",
            SectionLabel::Break => "break",
            SectionLabel::Outro => "outro",
        }
    }
}

/// One section of a song.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds (the next section's start).
    pub end_s: f64,
    /// What it is.
    pub label: SectionLabel,
    /// Its mean RMS over the loudest section's, 0..1.
    pub energy: f64,
}

/// How sections are found (the defaults were set on `testsong::sections_plan` songs; `docs/audio.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct SectionParams {
    /// Feature window, seconds.
    pub window_s: f64,
    /// Half-width of the novelty kernel, seconds: changes closer than this blur together.
    pub kernel_s: f64,
    /// Least novelty of a boundary (N is in -1..1).
    pub threshold: f64,
    /// Least time between two novelty boundaries, seconds.
    pub min_gap_s: f64,
    /// A boundary moves to a downbeat (or beat) this close, seconds.
    pub snap_s: f64,
    /// A window this many dB below the loudest window is silent.
    pub silence_db: f64,
    /// Shortest silence inside the song that is a break, seconds.
    pub min_break_s: f64,
}

impl Default for SectionParams {
    fn default() -> Self {
        Self {
            window_s: 0.5,
            kernel_s: 4.0,
            threshold: 0.25,
            min_gap_s: 4.0,
            snap_s: 1.5,
            silence_db: 35.0,
            min_break_s: 1.5,
        }
    }
}

/// The sections of an analysed song, in order, covering 0..duration; none for an empty song.
pub fn find(a: &MusicAnalysis, p: &SectionParams) -> Vec<Section> {
    if !(a.duration.is_finite() && a.duration > 0.0 && p.window_s.is_finite() && p.window_s > 0.0) {
        return Vec::new();
    }
    let n = ((a.duration / p.window_s).ceil() as usize).max(1);
    let loudness = window_loudness(a, n, p.window_s);
    let features = standardised(features(a, &loudness, n, p.window_s));
    let novelty = novelty(&features, ((p.kernel_s / p.window_s).round() as usize).max(1));
    let gap = ((p.min_gap_s / p.window_s).round() as usize).max(1);
    let grid = if a.downbeats.len() >= 2 { &a.downbeats } else { &a.beats };
    let breaks = silences(&loudness, p);
    let mut bounds: Vec<f64> = peaks(&novelty, p.threshold, gap)
        .into_iter()
        .map(|i| snap(i as f64 * p.window_s, grid, p.snap_s))
        // A break's own edges are exact; a novelty peak beside one is the same change.
        .filter(|t| {
            breaks
                .iter()
                .all(|(s, e)| (t - s).abs() > 0.5 * p.min_gap_s && (t - e).abs() > 0.5 * p.min_gap_s)
        })
        .collect();
    bounds.extend(breaks.iter().flat_map(|(s, e)| [*s, *e]));
    bounds.sort_by(f64::total_cmp);
    let mut edges = vec![0.0];
    for t in bounds {
        if t > 1.0 && t < a.duration - 1.0 && edges.last().is_none_or(|l| t - l >= 1.0) {
            edges.push(t);
        }
    }
    edges.push(a.duration);
    let means: Vec<f64> = edges.windows(2).map(|w| mean_rms(a, w[0], w[1])).collect();
    let loudest = means.iter().copied().fold(0.0, f64::max);
    let energy: Vec<f64> = means
        .iter()
        .map(|m| {
            if loudest > 0.0 {
                (m / loudest).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    // A section's intensity: the mean over its windows of every standardised feature (loud, bright, busy is high).
    let window_intensity: Vec<f64> = features
        .iter()
        .map(|f| f.iter().sum::<f64>() / f.len().max(1) as f64)
        .collect();
    let intensity: Vec<f64> = edges
        .windows(2)
        .map(|w| {
            let from = ((w[0] / p.window_s).round() as usize).min(n);
            let to = ((w[1] / p.window_s).round() as usize).clamp(from, n);
            let part = &window_intensity[from..to];
            part.iter().sum::<f64>() / part.len().max(1) as f64
        })
        .collect();
    let silent: Vec<bool> = edges
        .windows(2)
        .map(|w| {
            breaks
                .iter()
                .any(|(s, e)| (w[0] - s).abs() < 1e-9 && (w[1] - e).abs() < 1e-9)
        })
        .collect();
    let labels = labels(&intensity, &silent, &energy);
    edges
        .windows(2)
        .zip(labels.into_iter().zip(energy))
        .map(|(w, (label, energy))| Section {
            start_s: w[0],
            end_s: w[1],
            label,
            energy,
        })
        .collect()
}

/// Labels by intensity and place. The sounding sections' intensities are split into three levels (quiet, verse,
/// chorus), or two (quiet, chorus), or one, whichever is the most levels whose neighbouring class means lie
/// [`CLASS_GAP`] or more apart; the split of each count is Otsu's (the least within-class variance; Otsu, "A
/// threshold selection method from gray-level histograms", IEEE SMC 1979, applied to the sorted values). A mastered
/// song's verse is often as loud as its chorus, so loudness alone cannot tell them apart; the drums and the brighter
/// bands in the intensity can. The quiet level is the intro when first, the outro when last, a break below
/// [`QUIET_ENERGY`], else a verse; one level (no contrast) is all verse.
fn labels(intensity: &[f64], silent: &[bool], energy: &[f64]) -> Vec<SectionLabel> {
    let sounding: Vec<usize> = (0..intensity.len()).filter(|k| !silent[*k]).collect();
    let mut sorted: Vec<f64> = sounding.iter().map(|k| intensity[*k]).collect();
    sorted.sort_by(f64::total_cmp);
    let thresholds = [3, 2]
        .into_iter()
        .filter_map(|classes| otsu(&sorted, classes))
        .next()
        .unwrap_or_default();
    let levels = thresholds.len() + 1;
    let count = intensity.len();
    (0..count)
        .map(|k| {
            if silent[k] {
                return SectionLabel::Break;
            }
            // 0 is the quietest level.
            let level = thresholds.iter().filter(|t| intensity[k] >= **t).count();
            let quiet = level == 0 && levels > 1;
            match (level + 1 == levels && levels > 1, quiet) {
                (true, _) => SectionLabel::Chorus,
                (_, true) if k == 0 && count > 1 => SectionLabel::Intro,
                (_, true) if k + 1 == count && count > 1 => SectionLabel::Outro,
                (_, true) if energy[k] < QUIET_ENERGY => SectionLabel::Break,
                _ => SectionLabel::Verse,
            }
        })
        .collect()
}

/// Otsu's split of sorted `x` into `classes` contiguous classes (2 or 3): the lower edges of classes 1.. (each the
/// first value of its class), if every class is non-empty and neighbouring class means differ by [`CLASS_GAP`] or
/// more.
fn otsu(x: &[f64], classes: usize) -> Option<Vec<f64>> {
    let n = x.len();
    if n < classes {
        return None;
    }
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let within = |s: &[f64]| {
        let m = mean(s);
        s.iter().map(|v| (v - m).powi(2)).sum::<f64>()
    };
    // Every split into contiguous non-empty classes: cut points 0 < c1 < c2 < n (c2 = n for two classes).
    let cuts: Vec<Vec<usize>> = match classes {
        2 => (1..n).map(|c| vec![c]).collect(),
        3 => (1..n).flat_map(|a| (a + 1..n).map(move |b| vec![a, b])).collect(),
        _ => return None,
    };
    let parts = |c: &[usize]| {
        let mut edges = vec![0];
        edges.extend_from_slice(c);
        edges.push(n);
        edges.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>()
    };
    let best = cuts.into_iter().min_by(|a, b| {
        let cost = |c: &[usize]| parts(c).iter().map(|(s, e)| within(&x[*s..*e])).sum::<f64>();
        cost(a).total_cmp(&cost(b))
    })?;
    let means: Vec<f64> = parts(&best).iter().map(|(s, e)| mean(&x[*s..*e])).collect();
    means
        .windows(2)
        .all(|m| m[1] - m[0] >= CLASS_GAP)
        .then(|| best.iter().map(|c| x[*c]).collect())
}

/// The section at time `t` (the last one past the end), if any.
pub fn at(sections: &[Section], t: f64) -> Option<&Section> {
    let i = sections.partition_point(|s| s.end_s <= t);
    sections.get(i.min(sections.len().saturating_sub(1)))
}

/// Loudness of each window, dB of its mean RMS (-120 for silence).
fn window_loudness(a: &MusicAnalysis, n: usize, w: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let r = mean_rms(a, k as f64 * w, (k + 1) as f64 * w);
            if r > 1e-6 { 20.0 * r.log10() } else { -120.0 }
        })
        .collect()
}

/// Mean of the waveform's RMS buckets in `s..e` seconds (0 for none).
fn mean_rms(a: &MusicAnalysis, s: f64, e: f64) -> f64 {
    mean_in(&a.waveform.rms, a.waveform.rate, s, e)
}

/// Mean of the values of a curve sampled at `rate` per second whose samples start in `s..e` (0 for none).
fn mean_in(values: &[f32], rate: f64, s: f64, e: f64) -> f64 {
    if !(rate.is_finite() && rate > 0.0) || values.is_empty() {
        return 0.0;
    }
    let from = ((s * rate).floor().max(0.0) as usize).min(values.len());
    let to = ((e * rate).floor().max(0.0) as usize).clamp(from, values.len());
    let slice = &values[from..to];
    if slice.is_empty() {
        return 0.0;
    }
    slice.iter().map(|v| *v as f64).sum::<f64>() / slice.len() as f64
}

/// Per window: loudness (floored 60 dB below the loudest window), band levels, mean onset strength.
fn features(a: &MusicAnalysis, loudness: &[f64], n: usize, w: f64) -> Vec<Vec<f64>> {
    let top = loudness.iter().copied().fold(-120.0, f64::max);
    let onset_rate = if a.hop > 0.0 { 1.0 / a.hop } else { 0.0 };
    (0..n)
        .map(|k| {
            let (s, e) = (k as f64 * w, (k + 1) as f64 * w);
            let mut f = vec![loudness[k].max(top - 60.0)];
            f.extend(a.bands.values.iter().map(|b| mean_in(b, a.bands.rate, s, e)));
            f.push(mean_in(&a.onset_envelope, onset_rate, s, e));
            f
        })
        .collect()
}

/// Each dimension as z-scores over the windows (a constant dimension becomes 0).
fn standardised(mut f: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let dims = f.first().map_or(0, Vec::len);
    let n = f.len().max(1) as f64;
    for d in 0..dims {
        let mean = f.iter().map(|v| v[d]).sum::<f64>() / n;
        let var = f.iter().map(|v| (v[d] - mean).powi(2)).sum::<f64>() / n;
        let sd = var.sqrt();
        for v in f.iter_mut() {
            v[d] = if sd > 1e-9 { (v[d] - mean) / sd } else { 0.0 };
        }
    }
    f
}

/// Foote's novelty at every window edge i (between windows i - 1 and i), kernel half-width `half` windows.
fn novelty(f: &[Vec<f64>], half: usize) -> Vec<f64> {
    let n = f.len();
    let dims = f.first().map_or(1, Vec::len).max(1) as f64;
    let sim = |i: usize, j: usize| {
        let d2: f64 = f[i].iter().zip(&f[j]).map(|(x, y)| (x - y).powi(2)).sum();
        (-d2 / (2.0 * dims)).exp()
    };
    // Gaussian taper of the checkerboard, sigma half the half-width (Foote 2000, sec. 3).
    let h = half as isize;
    let sigma = 0.5 * half as f64;
    let taper = |a: isize| {
        let x = a as f64 + 0.5;
        (-(x * x) / (2.0 * sigma * sigma)).exp()
    };
    (0..=n)
        .map(|i| {
            let (mut sum, mut weight) = (0.0, 0.0);
            for a in -h..h {
                let Some(ia) = i.checked_add_signed(a).filter(|x| *x < n) else {
                    continue;
                };
                for b in -h..h {
                    let Some(ib) = i.checked_add_signed(b).filter(|x| *x < n) else {
                        continue;
                    };
                    let k = taper(a) * taper(b);
                    let sign = if (a < 0) == (b < 0) { 1.0 } else { -1.0 };
                    sum += sign * k * sim(ia, ib);
                    weight += k;
                }
            }
            // Inside one stretch the + and - parts cancel: N = 0. At the edges of the song only one side exists.
            if weight > 0.0 { 2.0 * sum / weight } else { 0.0 }
        })
        .collect()
}

/// Indices of the local maxima of `n` at or above `threshold`, each the largest within `gap` on either side (the
/// earliest of equals).
fn peaks(n: &[f64], threshold: f64, gap: usize) -> Vec<usize> {
    (0..n.len())
        .filter(|&i| {
            n[i] >= threshold
                && (i.saturating_sub(gap)..(i + gap + 1).min(n.len())).all(|j| n[j] < n[i] || (n[j] == n[i] && j >= i))
        })
        .collect()
}

/// `t` moved to the nearest time of `grid` within `within` seconds, else `t`.
fn snap(t: f64, grid: &[f64], within: f64) -> f64 {
    grid.iter()
        .copied()
        .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
        .filter(|g| (g - t).abs() <= within)
        .unwrap_or(t)
}

/// Silences inside the song (not touching its start or end): runs of windows `silence_db` below the loudest, at
/// least `min_break_s` long, as (start, end) seconds.
fn silences(loudness: &[f64], p: &SectionParams) -> Vec<(f64, f64)> {
    let top = loudness.iter().copied().fold(-120.0, f64::max);
    let quiet: Vec<bool> = loudness.iter().map(|l| *l < top - p.silence_db).collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < quiet.len() {
        if !quiet[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < quiet.len() && quiet[k] {
            k += 1;
        }
        let inside = start > 0 && k < quiet.len();
        if inside && (k - start) as f64 * p.window_s >= p.min_break_s {
            out.push((start as f64 * p.window_s, k as f64 * p.window_s));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::eval::f_measure;
    use crate::audio::testsong::{Section, SongPlan, Texture, render, sections_plan};
    use crate::audio::{AnalysisParams, analyze_samples};

    /// True boundaries of a generated song: every section's start after the first, and every break's start.
    fn truth(song: &crate::audio::testsong::GeneratedSong) -> Vec<f64> {
        let mut t: Vec<f64> = song.section_starts[1..].to_vec();
        t.extend(song.breaks.iter().map(|b| b.0));
        t.sort_by(f64::total_cmp);
        t
    }

    /// The label each texture's section should get: pads alone at the edges are the intro and outro, the song
    /// without drums is a verse, the full band a chorus.
    fn expected(plan: &SongPlan, k: usize) -> SectionLabel {
        let last = plan.sections.len() - 1;
        match plan.sections[k].texture {
            Texture::Full => SectionLabel::Chorus,
            Texture::PadsOnly if k == 0 => SectionLabel::Intro,
            Texture::PadsOnly if k == last => SectionLabel::Outro,
            Texture::NoDrums if k == last && plan.sections.iter().all(|s| s.texture != Texture::PadsOnly) => {
                SectionLabel::Outro
            }
            _ => SectionLabel::Verse,
        }
    }

    /// A song that opens on the full band, with no pads-only sections (two intensity levels, not three), made after
    /// the labelling was written.
    fn loud_start_plan(seed: u64, bpm: f64) -> SongPlan {
        let mut plan = sections_plan(seed, bpm);
        plan.sections = [
            (4, Texture::Full),
            (6, Texture::NoDrums),
            (6, Texture::Full),
            (4, Texture::NoDrums),
        ]
        .into_iter()
        .map(|(bars, texture)| Section {
            bars,
            texture,
            ..plan.sections[1].clone()
        })
        .collect();
        plan
    }

    #[test]
    fn sections_of_generated_songs_are_found_within_two_seconds_labelled_and_cover_the_song() {
        let mut scores = Vec::new();
        let plans = [
            sections_plan(1, 120.0),
            sections_plan(2, 100.0),
            sections_plan(23, 134.0),
            loud_start_plan(24, 112.0),
        ];
        for plan in &plans {
            let (seed, bpm) = (plan.seed, plan.sections[0].bpm_start);
            let song = render(plan, 16_000);
            let a = analyze_samples(&song.mono, song.rate, &AnalysisParams::default()).unwrap();
            let found = find(&a, &SectionParams::default());
            let bounds: Vec<f64> = found[1..].iter().map(|s| s.start_s).collect();
            let score = f_measure(&truth(&song), &bounds, 2.0);
            eprintln!(
                "seed {seed} at {bpm} BPM: truth {:?}, found {:?} (F {:.2})",
                truth(&song),
                found
                    .iter()
                    .map(|s| (s.start_s, s.label.name(), s.energy))
                    .collect::<Vec<_>>(),
                score.f_measure
            );
            // Every break is found as one.
            for brk in &song.breaks {
                assert!(
                    found
                        .iter()
                        .any(|s| s.label == SectionLabel::Break && s.start_s < brk.1 && s.end_s > brk.0),
                    "seed {seed}: {found:?}"
                );
            }
            // Every found section that lies mostly in one planned section has that section's label.
            for f in found.iter().filter(|s| s.label != SectionLabel::Break) {
                let mid = 0.5 * (f.start_s + f.end_s);
                let k = song.section_starts.partition_point(|s| *s <= mid) - 1;
                let planned_end = song.section_starts.get(k + 1).copied().unwrap_or(a.duration);
                let overlap = f.end_s.min(planned_end) - f.start_s.max(song.section_starts[k]);
                if overlap >= 0.75 * (f.end_s - f.start_s) {
                    assert_eq!(
                        f.label,
                        expected(plan, k),
                        "seed {seed}, section at {mid:.1} s: {found:?}"
                    );
                }
            }
            // They cover the song in order, and the same analysis gives the same sections.
            assert_eq!(found[0].start_s, 0.0);
            assert_eq!(found.last().map(|s| s.end_s), Some(a.duration));
            assert!(
                found
                    .windows(2)
                    .all(|w| w[0].end_s == w[1].start_s && w[0].start_s < w[0].end_s)
            );
            assert!(found.iter().all(|s| (0.0..=1.0).contains(&s.energy)));
            assert_eq!(find(&a, &SectionParams::default()), found);
            scores.push(score.f_measure);
        }
        let mean = scores.iter().sum::<f64>() / scores.len() as f64;
        assert!(mean >= 0.8, "boundary F-measure {scores:?}");
    }

    #[test]
    fn otsu_splits_clear_levels_and_refuses_a_flat_song() {
        assert_eq!(otsu(&[0.0, 0.1, 1.0, 1.1, 2.0, 2.1], 3), Some(vec![1.0, 2.0]));
        assert_eq!(otsu(&[0.0, 0.1, 1.0, 1.1], 2), Some(vec![1.0]));
        assert_eq!(otsu(&[0.0, 0.1, 0.2, 0.3], 3), None);
        assert_eq!(otsu(&[0.0, 0.1, 0.2, 0.3], 2), None);
        let flat = labels(&[0.1, 0.0, 0.2], &[false; 3], &[1.0; 3]);
        assert_eq!(flat, vec![SectionLabel::Verse; 3]);
    }
}
