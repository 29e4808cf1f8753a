//! Scoring against annotations the way mir_eval does: an F-measure over a one-to-one matching of estimated to
//! reference events within a window (mir_eval `onset.f_measure`, +-50 ms; `beat.f_measure`, +-70 ms). No beats are
//! trimmed (mir_eval's `beat.evaluate` drops the first 5 s first; its `f_measure` does not, and neither do we).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{AnalysisParams, AudioError, MusicAnalysis};
use crate::files::FileError;

/// mir_eval's onset window, seconds.
pub const ONSET_WINDOW: f64 = 0.05;
/// mir_eval's beat F-measure window, seconds.
pub const BEAT_WINDOW: f64 = 0.07;

/// Precision, recall and F-measure of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// Matched estimates over all estimates.
    pub precision: f64,
    /// Matched references over all references.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f_measure: f64,
    /// Matched pairs.
    pub matched: usize,
    /// Reference events.
    pub reference: usize,
    /// Estimated events.
    pub estimated: usize,
}

/// The size of a maximum one-to-one matching of `estimated` to `reference` events no more than `window` apart.
///
/// Events on a line with one window form an interval graph, where matching each reference (in time order) to the
/// earliest unmatched estimate it can reach is maximum: the same count as mir_eval's bipartite matching.
pub fn match_count(reference: &[f64], estimated: &[f64], window: f64) -> usize {
    let mut r: Vec<f64> = reference.to_vec();
    let mut e: Vec<f64> = estimated.to_vec();
    r.sort_by(f64::total_cmp);
    e.sort_by(f64::total_cmp);
    let (mut j, mut matched) = (0, 0);
    for &t in &r {
        while j < e.len() && (t - e[j]) > window {
            j += 1;
        }
        if j < e.len() && (e[j] - t).abs() <= window {
            matched += 1;
            j += 1;
        }
    }
    matched
}

/// The F-measure of `estimated` against `reference` within `window` seconds (0 when either is empty, as mir_eval).
pub fn f_measure(reference: &[f64], estimated: &[f64], window: f64) -> Score {
    let matched = match_count(reference, estimated, window);
    let (precision, recall) = if reference.is_empty() || estimated.is_empty() {
        (0.0, 0.0)
    } else {
        (
            matched as f64 / estimated.len() as f64,
            matched as f64 / reference.len() as f64,
        )
    };
    let f_measure = if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    };
    Score {
        precision,
        recall,
        f_measure,
        matched,
        reference: reference.len(),
        estimated: estimated.len(),
    }
}

/// The F-measure in every `length`-second window from 0 (the last one ending at `end`): (window start, score) for
/// each window that holds a reference event. A tracker that collapses after a tempo change or a break fails its
/// windows even where the whole-song F-measure still looks good.
pub fn windowed_f_measure(
    reference: &[f64],
    estimated: &[f64],
    window: f64,
    length: f64,
    end: f64,
) -> Vec<(f64, Score)> {
    let mut out = Vec::new();
    if !(length > 0.0 && end.is_finite()) {
        return out;
    }
    let mut from = 0.0;
    while from < end {
        let to = from + length;
        let inside = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|t| (from..to).contains(t)).collect() };
        let r = inside(reference);
        if !r.is_empty() {
            out.push((from, f_measure(&r, &inside(estimated), window)));
        }
        from = to;
    }
    out
}

/// Reads an annotation file: one event a line, its time in seconds in the first column; blank lines and lines
/// starting with `#` are skipped (the madmom annotations carry a header and beat numbers in a second column).
pub fn read_annotations(path: &Path) -> Result<Vec<f64>, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    let mut times = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let first = line.split_whitespace().next().unwrap_or("");
        match first.parse::<f64>() {
            Ok(t) if t.is_finite() => times.push(t),
            _ => {
                return Err(FileError {
                    path: path.to_path_buf(),
                    position: Some((i + 1, 1)),
                    message: format!("`{first}` is not a time in seconds"),
                });
            }
        }
    }
    Ok(times)
}

/// An audio file with its annotation files (same name, `.onsets` and `.beats`), where they exist.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AnnotatedSong {
    /// The audio file.
    pub audio: PathBuf,
    /// Onset annotations.
    pub onsets: Option<PathBuf>,
    /// Beat annotations.
    pub beats: Option<PathBuf>,
}

/// Every audio file under `dir` (recursively, in path order) that has onset or beat annotations.
pub fn find_annotated(dir: &Path) -> Vec<AnnotatedSong> {
    let mut songs = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let audio = matches!(
                path.extension()
                    .and_then(|e| e.to_str())
                    .map(|e| e.to_ascii_lowercase())
                    .as_deref(),
                Some("wav" | "flac" | "mp3" | "ogg")
            );
            if !audio {
                continue;
            }
            let sibling = |ext: &str| Some(path.with_extension(ext)).filter(|p| p.is_file());
            let (onsets, beats) = (sibling("onsets"), sibling("beats"));
            if onsets.is_some() || beats.is_some() {
                songs.push(AnnotatedSong {
                    audio: path.clone(),
                    onsets,
                    beats,
                });
            }
        }
    }
    songs.sort_by(|a, b| a.audio.cmp(&b.audio));
    songs
}

/// One song's scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SongScore {
    /// The audio file.
    pub audio: PathBuf,
    /// Onset score (+-50 ms), where the song has onset annotations.
    pub onsets: Option<Score>,
    /// Beat score (+-70 ms), where the song has beat annotations.
    pub beats: Option<Score>,
}

/// Why a song could not be scored.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The audio could not be analysed.
    #[error("{0}: {1}")]
    Audio(PathBuf, AudioError),
    /// An annotation file is unreadable.
    #[error(transparent)]
    Annotation(#[from] FileError),
}

/// Scores an analysis against a song's annotations.
pub fn score(song: &AnnotatedSong, analysis: &MusicAnalysis) -> Result<SongScore, EvalError> {
    let onsets = match &song.onsets {
        Some(p) => Some(f_measure(&read_annotations(p)?, &analysis.onset_times(), ONSET_WINDOW)),
        None => None,
    };
    let beats = match &song.beats {
        Some(p) => Some(f_measure(&read_annotations(p)?, &analysis.beats, BEAT_WINDOW)),
        None => None,
    };
    Ok(SongScore {
        audio: song.audio.clone(),
        onsets,
        beats,
    })
}

/// Analyses a song (without the cache) and scores it.
pub fn evaluate(song: &AnnotatedSong, params: &AnalysisParams) -> Result<SongScore, EvalError> {
    let analysis = super::analyze_file(&song.audio, params).map_err(|e| EvalError::Audio(song.audio.clone(), e))?;
    score(song, &analysis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_is_one_to_one_and_maximum() {
        assert_eq!(match_count(&[1.0, 1.09], &[1.04, 1.13], 0.05), 2);
        assert_eq!(match_count(&[1.0], &[0.99, 1.01], 0.05), 1);
        assert_eq!(match_count(&[1.0, 1.01], &[1.0], 0.05), 1);
        assert_eq!(match_count(&[1.0], &[1.2], 0.05), 0);
    }

    #[test]
    fn scores_match_mir_eval_conventions() {
        let s = f_measure(&[1.0, 2.0, 3.0, 4.0], &[1.01, 2.2, 3.0], 0.05);
        assert_eq!(s.matched, 2);
        assert!((s.precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.recall - 0.5).abs() < 1e-12);
        assert!((s.f_measure - 4.0 / 7.0).abs() < 1e-12);
        assert_eq!(f_measure(&[], &[1.0], 0.05).f_measure, 0.0);
        assert_eq!(f_measure(&[1.0], &[], 0.05).f_measure, 0.0);
    }

    #[test]
    fn annotations_skip_comments_and_extra_columns() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.beats");
        std::fs::write(&p, "# header\n0.5\t1\n\n1.0 2\n").unwrap();
        assert_eq!(read_annotations(&p).unwrap(), vec![0.5, 1.0]);
        std::fs::write(&p, "0.5\nx\n").unwrap();
        assert!(read_annotations(&p).unwrap_err().to_string().contains(":2:1:"));
    }
}
