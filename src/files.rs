//! Reading RON files with located errors, and writing outputs atomically.
//!
//! Every file leafsong reads (clips, trends, later scenes) goes through [`read_ron`], so every parse error reads
//! `file:line:column: message`; every file it writes goes through [`write_atomic`], so an interrupted run never leaves
//! a half-written output behind.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// An error reading or parsing a file, with the place it happened.
#[derive(Debug, thiserror::Error)]
pub struct FileError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line and column of the problem, where the parser knows it.
    pub position: Option<(usize, usize)>,
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => write!(f, "{}:{}:{}: {}", self.path.display(), line, col, self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl FileError {
    /// An error about a whole file or one named field, without a line and column.
    pub fn new(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            position: None,
            message: message.into(),
        }
    }
}

/// Parses RON text that came from `path` (used for messages only).
pub fn parse_ron<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, FileError> {
    ron::Options::default().from_str::<T>(text).map_err(|e| FileError {
        path: path.to_path_buf(),
        position: Some((e.span.start.line, e.span.start.col)),
        message: e.code.to_string(),
    })
}

/// Reads and parses a RON file.
pub fn read_ron<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, format!("cannot read: {e}")))?;
    parse_ron(&text, path)
}

/// Serializes a value as pretty RON.
pub fn to_ron<T: serde::Serialize>(value: &T) -> String {
    to_ron_depth(value, 3)
}

/// Serializes a value as pretty RON, nesting deeper than `depth` written on one line.
pub fn to_ron_depth<T: serde::Serialize>(value: &T, depth: usize) -> String {
    let config = ron::ser::PrettyConfig::new()
        .depth_limit(depth)
        .separate_tuple_members(false);
    // Serializing our own plain data types cannot fail: they hold no maps with non-string keys or other
    // constructs RON rejects.
    ron::ser::to_string_pretty(value, config).unwrap_or_else(|e| panic!("RON serialization of plain data failed: {e}"))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so readers never see a
/// partial file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_error_has_line_and_column() {
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct P {
            a: f64,
        }
        let err = parse_ron::<P>("(\n  a: oops,\n)", Path::new("x.ron")).unwrap_err();
        let text = err.to_string();
        assert!(text.starts_with("x.ron:2:"), "{text}");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}
