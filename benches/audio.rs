//! Music analysis speed and memory (`cargo bench --bench audio`).
//!
//! Workload: a 180 s, 44.1 kHz, 16-bit mono WAV made by looping the annotated test songs `steady_118.wav` and
//! `ramp_hard_96_128.wav` from the folder `LEAFSONG_BENCH_SONGS` names (or the synthetic test song without it),
//! written to a temporary folder.
//!
//! - criterion: the whole analysis of the file (decode + STFT + onsets + tempo + beats, no cache), in process, on
//!   one core (the analysis is single-threaded), and the analysis of the decoded samples alone;
//! - side by side in the same run: `leafsong analyze FILE --json --no-cache` as a process against Debian's
//!   `aubioonset -i FILE` followed by `aubiotrack -i FILE`, both pinned to one core with `taskset` where it exists,
//!   alternating, median of 7 runs each; the ratio is printed;
//! - peak resident memory of `leafsong analyze` on a 600 s version of the same file, with `/usr/bin/time -v`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use leafsong::audio::{self, AnalysisParams, testsong};

const RATE: u32 = 44_100;

/// Mono 16-bit samples of the annotated test songs (or the synthetic test song), looped to `seconds`.
fn looped_songs(seconds: f64) -> (Vec<i16>, &'static str) {
    let dir = std::env::var_os("LEAFSONG_BENCH_SONGS").map(PathBuf::from);
    let mut source: Vec<i16> = Vec::new();
    for path in dir
        .iter()
        .flat_map(|d| ["steady_118.wav", "ramp_hard_96_128.wav"].map(|n| d.join(n)))
    {
        if let Ok(mut r) = hound::WavReader::open(&path) {
            let spec = r.spec();
            if spec.sample_rate == RATE && spec.channels == 1 && spec.bits_per_sample == 16 {
                source.extend(r.samples::<i16>().map_while(Result::ok));
            }
        }
    }
    let what = if source.is_empty() {
        let song = testsong::song(RATE, 60.0, 96.0, 128.0);
        source = song.mono().iter().map(|x| (x * 32767.0).round() as i16).collect();
        "the synthetic test song, looped"
    } else {
        "the test songs steady_118 + ramp_hard_96_128, looped"
    };
    let n = (seconds * RATE as f64) as usize;
    (source.iter().cycle().take(n).copied().collect(), what)
}

fn write_wav(path: &Path, samples: &[i16]) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: RATE,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("temporary WAV");
    for s in samples {
        w.write_sample(*s).expect("temporary WAV");
    }
    w.finalize().expect("temporary WAV");
}

fn has(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Runs a command line (pinned to CPU 0 where taskset exists), discarding its output; its wall time.
fn run_timed(args: &[&str], pin: bool) -> Duration {
    let mut cmd = if pin {
        let mut c = Command::new("taskset");
        c.args(["-c", "0"]).args(args);
        c
    } else {
        let mut c = Command::new(args[0]);
        c.args(&args[1..]);
        c
    };
    let start = Instant::now();
    let status = cmd.stdout(Stdio::null()).stderr(Stdio::null()).status();
    let took = start.elapsed();
    assert!(status.is_ok_and(|s| s.success()), "{args:?} failed");
    took
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// leafsong analyze against aubioonset + aubiotrack on the same file, alternating.
fn side_by_side(file: &Path) {
    if !(has("aubioonset") && has("aubiotrack")) {
        println!("aubio: skipped (aubioonset/aubiotrack not installed: apt-get install aubio-tools)");
        return;
    }
    let pin = has("taskset");
    let f = file.to_str().expect("temporary path");
    let leafsong = env!("CARGO_BIN_EXE_leafsong");
    let (mut ours, mut aubio) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        ours.push(run_timed(&[leafsong, "analyze", f, "--json", "--no-cache"], pin));
        aubio.push(run_timed(&["aubioonset", "-i", f], pin) + run_timed(&["aubiotrack", "-i", f], pin));
    }
    let (ours, aubio) = (median(ours), median(aubio));
    println!(
        "side by side, 180 s WAV, one core{}: leafsong analyze {:.3} s ({:.0}x real time); aubioonset + aubiotrack \
         {:.3} s; aubio / leafsong = {:.2}",
        if pin { " (taskset -c 0)" } else { "" },
        ours.as_secs_f64(),
        180.0 / ours.as_secs_f64(),
        aubio.as_secs_f64(),
        aubio.as_secs_f64() / ours.as_secs_f64()
    );
}

/// Peak resident memory of `leafsong analyze` on a 600 s file, against the size of its decoded mono signal.
fn peak_memory(file: &Path) {
    if !Path::new("/usr/bin/time").exists() {
        println!("memory: skipped (/usr/bin/time not installed: apt-get install time)");
        return;
    }
    let out = Command::new("/usr/bin/time")
        .args(["-v", env!("CARGO_BIN_EXE_leafsong"), "analyze"])
        .arg(file)
        .args(["--json", "--no-cache"])
        .stdout(Stdio::null())
        .output()
        .expect("/usr/bin/time runs");
    let text = String::from_utf8_lossy(&out.stderr);
    let kb: Option<f64> = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes): "))
        .and_then(|v| v.trim().parse().ok());
    let mono_mb = 600.0 * RATE as f64 * 4.0 / 1e6;
    match kb {
        Some(kb) => println!(
            "memory, 600 s WAV: peak RSS {:.1} MB; the decoded mono f32 signal would be {mono_mb:.1} MB ({:.2}x)",
            kb * 1024.0 / 1e6,
            kb * 1024.0 / 1e6 / mono_mb
        ),
        None => println!("memory: /usr/bin/time printed no maximum resident set size"),
    }
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let (samples, what) = looped_songs(600.0);
    let long: PathBuf = dir.path().join("song600.wav");
    let file: PathBuf = dir.path().join("song180.wav");
    write_wav(&long, &samples);
    write_wav(&file, &samples[..180 * RATE as usize]);
    println!("workload: 180 s, 44.1 kHz, 16-bit mono WAV of {what}");
    let params = AnalysisParams::default();

    let mut group = c.benchmark_group("audio");
    group.sample_size(10).measurement_time(Duration::from_secs(8));
    group.bench_function("analyze_file_180s_44k", |b| {
        b.iter(|| audio::analyze_file(&file, &params).expect("analysis"))
    });
    let mono: Vec<f32> = samples[..180 * RATE as usize]
        .iter()
        .map(|s| *s as f32 / 32768.0)
        .collect();
    group.bench_function("analyze_samples_180s_44k", |b| {
        b.iter(|| audio::analyze_samples(&mono, RATE, &params).expect("analysis"))
    });
    group.finish();

    side_by_side(&file);
    peak_memory(&long);
}

criterion_group!(benches, bench);
criterion_main!(benches);
