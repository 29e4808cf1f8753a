//! The analysis cache: one JSON file per analysis, in the platform cache folder or one the user names, never beside
//! the audio. The key is the blake3 hash of the audio file's bytes, the analyser version and a hash of the
//! parameters, so moving or renaming a song still hits, and editing it, changing a parameter or upgrading the
//! analyser misses. A cache file that cannot be read or parsed is a miss, and is rewritten.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::{ANALYSER_VERSION, AnalysisParams, AudioError, MusicAnalysis};

/// Where analyses are cached.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum CachePolicy {
    /// The platform's cache folder (`$XDG_CACHE_HOME` or `~/.cache` on Linux, `~/Library/Caches` on macOS,
    /// `%LOCALAPPDATA%` on Windows), under `leafsong/audio`; no cache where the platform has none.
    #[default]
    Platform,
    /// This folder (created if missing).
    Dir(PathBuf),
    /// No cache: always analyse.
    Off,
}

impl CachePolicy {
    /// The cache folder, if caching is on.
    pub fn dir(&self) -> Option<PathBuf> {
        match self {
            CachePolicy::Platform => dirs::cache_dir().map(|d| d.join("leafsong").join("audio")),
            CachePolicy::Dir(d) => Some(d.clone()),
            CachePolicy::Off => None,
        }
    }
}

/// What the cache did for one analysis.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheOutcome {
    /// Caching is off.
    Off,
    /// The analysis came from this cache file; nothing was decoded.
    Hit(PathBuf),
    /// The audio was analysed and the result stored in this file.
    Stored(PathBuf),
    /// The audio was analysed but the result could not be stored (the analysis is still good).
    StoreFailed(String),
}

/// The cache key of the audio file at `path` under `params`.
pub fn key(path: &Path, params: &AnalysisParams) -> Result<String, AudioError> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = blake3::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut total = 0u64;
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        total += n as u64;
        hasher.update(&buf[..n]);
    }
    if total == 0 {
        return Err(AudioError::Empty);
    }
    let params_json = serde_json::to_vec(params).map_err(|e| AudioError::Params(e.to_string()))?;
    let params_hash = blake3::hash(&params_json).to_hex();
    Ok(format!(
        "{}-v{ANALYSER_VERSION}-{}",
        hasher.finalize().to_hex(),
        &params_hash.as_str()[..16]
    ))
}

/// The cache file of `key` in `dir`.
pub fn file(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.json"))
}

/// The cached analysis of `key`, if there is a readable one of this analyser version.
pub fn load(dir: &Path, key: &str) -> Option<MusicAnalysis> {
    let bytes = std::fs::read(file(dir, key)).ok()?;
    let analysis: MusicAnalysis = serde_json::from_slice(&bytes).ok()?;
    (analysis.analyser_version == ANALYSER_VERSION).then_some(analysis)
}

/// Stores `analysis` under `key` in `dir` (atomically: readers never see half a file).
pub fn store(dir: &Path, key: &str, analysis: &MusicAnalysis) -> std::io::Result<PathBuf> {
    let path = file(dir, key);
    let bytes = serde_json::to_vec(analysis).map_err(std::io::Error::other)?;
    crate::files::write_atomic(&path, &bytes)?;
    Ok(path)
}
