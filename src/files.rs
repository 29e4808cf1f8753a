//! Reading RON files with located errors, naming files or built-ins, and writing outputs atomically.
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

/// What a name in a scene or on the command line means: a built-in, or a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Named {
    /// A built-in, by its name.
    Builtin(String),
    /// A file, resolved against the base folder.
    File(PathBuf),
}

/// The one rule for names, in scenes and on the command line alike: a name with a folder separator or an extension
/// (`leaves/oak.ron`, `mine.svg`, `./mine`) is a file, relative to `base` (the scene's folder, or the working folder
/// for the command line) unless absolute; any other name (`maple`) is a built-in. Whether a file of that name
/// exists plays no part, so one name never means two things.
pub fn named(name: &str, base: &Path) -> Named {
    if names_a_file(name) {
        Named::File(resolve(base, name))
    } else {
        Named::Builtin(name.to_string())
    }
}

/// Whether `name` is a file name under [`named`]'s rule (a folder separator or an extension).
pub fn names_a_file(name: &str) -> bool {
    name.contains('/') || name.contains(std::path::MAIN_SEPARATOR) || Path::new(name).extension().is_some()
}

/// A path named in a scene, relative to `base` (the scene's folder) unless absolute.
pub fn resolve(base: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() { p.to_path_buf() } else { base.join(p) }
}

/// The built-ins of one kind (clips, leaves, trends), for [`load_named`].
pub struct Builtins<'a, T> {
    /// What they are, for messages: "clip", "leaf", "trend".
    pub what: &'a str,
    /// Every built-in name.
    pub names: &'a [&'a str],
    /// The built-in of a name.
    pub get: fn(&str) -> Option<T>,
}

/// Loads what `name` means under [`named`]'s rule: the built-in, or the file through `load`. An unknown built-in
/// name is an error that lists the built-ins and says how to name a file.
pub fn load_named<T>(
    name: &str,
    base: &Path,
    builtins: &Builtins<'_, T>,
    load: impl FnOnce(&Path) -> Result<T, FileError>,
) -> Result<T, FileError> {
    match named(name, base) {
        Named::File(path) => load(&path),
        Named::Builtin(n) => (builtins.get)(&n).ok_or_else(|| {
            FileError::new(
                &n,
                format!(
                    "no built-in {} of this name (built-ins: {}); a file needs a folder or an extension, as `./{n}.ron`",
                    builtins.what,
                    builtins.names.join(", ")
                ),
            )
        }),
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

/// A file format that is parsed, then checked: clips, leaf drawings, trends. [`parse_validated`] and
/// [`read_validated`] are the one way to read one, so every reader reports a parse error at its line and column and
/// an invalid value against the file.
pub trait Validated: DeserializeOwned {
    /// Why a parsed value is invalid.
    type Invalid: fmt::Display;
    /// Checks a parsed value.
    fn validate(&self) -> Result<(), Self::Invalid>;
}

/// Parses RON text that came from `path`, then validates it.
pub fn parse_validated<T: Validated>(text: &str, path: &Path) -> Result<T, FileError> {
    let value: T = parse_ron(text, path)?;
    checked(value, path)
}

/// Reads and parses a RON file, then validates it.
pub fn read_validated<T: Validated>(path: &Path) -> Result<T, FileError> {
    let value: T = read_ron(path)?;
    checked(value, path)
}

/// `value` if it is valid, else its problem against `path` (for values built another way, as from SVG).
pub fn checked<T: Validated>(value: T, path: &Path) -> Result<T, FileError> {
    value.validate().map_err(|e| FileError::new(path, e.to_string()))?;
    Ok(value)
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
    fn a_name_is_a_file_only_with_a_folder_or_an_extension() {
        let base = Path::new("scenes");
        assert_eq!(named("maple", base), Named::Builtin("maple".into()));
        assert_eq!(named("maple.ron", base), Named::File(PathBuf::from("scenes/maple.ron")));
        assert_eq!(named("./maple", base), Named::File(PathBuf::from("scenes/./maple")));
        assert_eq!(
            named("leaves/oak.svg", base),
            Named::File(PathBuf::from("scenes/leaves/oak.svg"))
        );
        assert_eq!(
            named("/abs/clip.ron", base),
            Named::File(PathBuf::from("/abs/clip.ron"))
        );
        let numbers = Builtins {
            what: "number",
            names: &["one"],
            get: |n| (n == "one").then_some(1),
        };
        let never = |_: &Path| -> Result<i32, FileError> { panic!("not a file") };
        assert_eq!(load_named("one", base, &numbers, never).unwrap(), 1);
        let e = load_named("two", base, &numbers, never).unwrap_err().to_string();
        assert!(
            e.starts_with("two: no built-in number") && e.contains("one") && e.contains("./two.ron"),
            "{e}"
        );
        let file = load_named("two.ron", base, &numbers, |p| Err(FileError::new(p, "cannot read")));
        assert_eq!(file.unwrap_err().path, PathBuf::from("scenes/two.ron"));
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
