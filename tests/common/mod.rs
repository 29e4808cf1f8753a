//! What the integration tests share: running the `leafsong` binary, a built-in example's unit library, inputs that
//! may be absent (tools, the shared data), and the dense 500-leaf scene that benches and examples use as well.

// Each test binary compiles this module and uses its own part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use leafsong::synth::UnitLibrary;
use leafsong::trajectory::TrendOperator;

/// 500 leaves on a 1080p canvas, all falling at once (benches/render.rs, benches/plugin.rs, examples/video_bench.rs).
pub const DENSE_500: &str = include_str!("dense_500.ron");

/// Runs the `leafsong` binary in `dir`.
pub fn leafsong(args: &[&str], dir: &Path) -> Output {
    leafsong_with_path(args, dir, None)
}

/// Runs the `leafsong` binary in `dir`, with `PATH` replaced by `path` if given (to hide a tool).
pub fn leafsong_with_path(args: &[&str], dir: &Path, path: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_leafsong"));
    c.args(args).current_dir(dir);
    if let Some(p) = path {
        c.env("PATH", p);
    }
    c.output().expect("the leafsong binary runs")
}

/// The unit library of a built-in example clip, with the default trend operator.
pub fn library(name: &str) -> UnitLibrary {
    let clip = leafsong::example::builtin(name).unwrap_or_else(|| panic!("`{name}` is a built-in clip"));
    UnitLibrary::new(clip, TrendOperator::default()).unwrap_or_else(|e| panic!("`{name}` plans: {e}"))
}

/// Whether this run is CI's (`CI=true`), where a test that cannot run fails instead of skipping.
pub fn under_ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

/// Says that a test input is absent: a skip, said on stderr, locally; a failure under `CI=true`.
pub fn missing(what: &str) {
    assert!(!under_ci(), "{what} is absent and CI=true: the test cannot run");
    eprintln!("SKIPPED: {what} is absent");
}

/// Whether `tool` runs (`tool -version`, which ffmpeg and ffprobe take).
pub fn have(tool: &str) -> bool {
    Command::new(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether every tool is on the PATH; if one is not, [`missing`] says so (and fails under CI).
pub fn require_tools(tools: &[&str], install: &str) -> bool {
    match tools.iter().find(|t| !have(t)) {
        None => true,
        Some(t) => {
            missing(&format!("`{t}` ({install})"));
            false
        }
    }
}

/// A folder of the shared test data beside the checkout (`../shared/data/<sub>`), if present; its absence goes
/// through [`missing`].
pub fn shared_data(sub: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(sub);
    if p.is_dir() {
        return Some(p);
    }
    missing(&format!("../shared/data/{sub}"));
    None
}

/// Writes mono samples as a 16-bit WAV.
pub fn write_wav(path: &Path, samples: &[f32], rate: u32) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("the test song's WAV is writable");
    for x in samples {
        w.write_sample((x.clamp(-1.0, 1.0) * 32767.0) as i16)
            .expect("WAV sample written");
    }
    w.finalize().expect("WAV finalized");
}

/// A generated test song of `seconds` (120 BPM, drums, bass and pad; `leafsong::audio::testsong::song`) written to
/// `dir/name`: a WAV, or for another extension the WAV encoded by ffmpeg (`.ogg` Vorbis, `.m4a` AAC, `.mp3`).
/// `None`, through [`require_tools`], where ffmpeg is needed and missing.
pub fn test_song(dir: &Path, name: &str, seconds: f64) -> Option<PathBuf> {
    let song = leafsong::audio::testsong::song(22_050, seconds, 120.0, 120.0);
    let wav = dir.join(format!("{name}.source.wav"));
    write_wav(&wav, &song.mono(), song.rate);
    let out = dir.join(name);
    if name.ends_with(".wav") {
        std::fs::rename(&wav, &out).expect("WAV renamed");
        return Some(out);
    }
    if !require_tools(&["ffmpeg"], "encoding the test song needs it; apt-get install ffmpeg") {
        return None;
    }
    let codec: &[&str] = match Path::new(name).extension().and_then(|e| e.to_str()) {
        Some("ogg") => &["-c:a", "libvorbis", "-q:a", "4"],
        Some("m4a") => &["-c:a", "aac", "-b:a", "128k"],
        _ => &[],
    };
    let status = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y", "-i"])
        .arg(&wav)
        .args(codec)
        .arg(&out)
        .status()
        .expect("ffmpeg runs");
    assert!(status.success(), "ffmpeg encodes the test song to {name}");
    Some(out)
}
