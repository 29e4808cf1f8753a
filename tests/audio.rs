//! Music analysis: decoding every kind of file, the accuracy targets on the shared songs, bad input, sample-rate
//! and channel independence, the cache, and the `analyze` command's contract.

mod common;

use common::{missing, shared_data};

use std::path::Path;
use std::process::Command;

use leafsong::audio::{
    self, AnalysisParams, AnalyzeOptions, AudioError, CacheOutcome, CachePolicy, MusicAnalysis, eval, testsong,
};

#[derive(Clone, Copy)]
enum Format {
    I16,
    I24,
    F32,
}

/// Writes channels (each the same length) as a WAV file.
fn write_wav(path: &Path, rate: u32, channels: &[Vec<f32>], format: Format) {
    let (bits, sample_format) = match format {
        Format::I16 => (16, hound::SampleFormat::Int),
        Format::I24 => (24, hound::SampleFormat::Int),
        Format::F32 => (32, hound::SampleFormat::Float),
    };
    let spec = hound::WavSpec {
        channels: channels.len() as u16,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format,
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for i in 0..channels[0].len() {
        for c in channels {
            let x = c[i];
            match format {
                Format::I16 => w
                    .write_sample((x * 32767.0).round().clamp(-32768.0, 32767.0) as i16)
                    .unwrap(),
                Format::I24 => w.write_sample((x * 8_388_607.0).round() as i32).unwrap(),
                Format::F32 => w.write_sample(x).unwrap(),
            }
        }
    }
    w.finalize().unwrap();
}

fn no_cache(path: &Path) -> Result<MusicAnalysis, AudioError> {
    audio::analyze(
        path,
        &AnalyzeOptions {
            cache: CachePolicy::Off,
            ..AnalyzeOptions::default()
        },
    )
}

/// Everything a consumer may rely on, whatever the input.
fn assert_well_formed(a: &MusicAnalysis) {
    assert!(a.duration.is_finite() && a.duration >= 0.0);
    assert!(a.hop > 0.0);
    let frames = (a.duration / a.hop).ceil() as usize;
    assert!(
        a.onset_envelope.len().abs_diff(frames) <= 1,
        "{} vs {frames}",
        a.onset_envelope.len()
    );
    assert!(a.onset_envelope.iter().all(|v| v.is_finite() && *v >= 0.0));
    let end = a.duration + a.hop;
    assert!(a.onsets.windows(2).all(|w| w[0].time < w[1].time));
    assert!(
        a.onsets
            .iter()
            .all(|o| (0.0..=end).contains(&o.time) && o.strength.is_finite())
    );
    assert!(a.beats.windows(2).all(|w| w[0] < w[1]));
    assert!(a.beats.iter().all(|b| (0.0..=end).contains(b)));
    assert!(
        a.tempo
            .iter()
            .all(|p| (50.0..=230.0).contains(&p.bpm) && (0.0..=end).contains(&p.time))
    );
    assert!(a.waveform.min.iter().zip(&a.waveform.max).all(|(lo, hi)| lo <= hi));
    assert_eq!(a.waveform.rms.len(), a.waveform.min.len());
    assert!(a.waveform.rms.iter().all(|r| r.is_finite() && *r >= 0.0));
    assert!(a.downbeats.windows(2).all(|w| w[0] < w[1]));
    assert!(a.downbeats.iter().all(|d| a.beats.contains(d)));
    assert!(a.meter.is_some() || a.downbeats.is_empty());
    assert!(a.bands.values.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
    assert!(a.beat_tempo_curve().iter().all(|p| p.bpm.is_finite() && p.bpm >= 50.0));
    if let Some(bpm) = a.tempo_bpm() {
        assert!(bpm.is_finite());
    }
}

/// Beat lists that agree: the same count and every beat within `tolerance` seconds.
fn assert_same_beats(a: &[f64], b: &[f64], tolerance: f64) {
    assert_eq!(a.len(), b.len(), "\n{a:?}\n{b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tolerance, "{x} vs {y}\n{a:?}\n{b:?}");
    }
}

#[test]
fn accuracy_targets_on_the_shared_songs() {
    let Some(data) = shared_data("") else {
        eprintln!("skipped the accuracy targets: ../shared/data is absent");
        return;
    };
    let params = AnalysisParams::default();
    // (song, onset F target, beat F target, metre); the madmom sample's scores are reported, with regression floors.
    // Both songs are 4/4: the annotations carry no bars, but in ramp_hard's drum sections the kick falls on every
    // other beat and both sections enter on beats 10 and 46 (counted from 0), two bars of four apart.
    let targets = [
        ("songs/steady_118.wav", 0.98, 0.95, Some("4/4")),
        ("songs/ramp_hard_96_128.wav", 0.85, 0.95, Some("4/4")),
        ("madmom-sample/sample.wav", 0.8, 0.0, None),
    ];
    let songs = eval::find_annotated(&data);
    for (name, onset_target, beat_target, meter) in targets {
        let Some(song) = songs.iter().find(|s| s.audio.ends_with(name)) else {
            missing(name);
            continue;
        };
        let a = audio::analyze_file(&song.audio, &params).unwrap();
        let score = eval::score(song, &a).unwrap();
        if let Some(meter) = meter {
            assert_eq!(a.meter.map(|m| m.to_string()).as_deref(), Some(meter), "{name}");
        }
        let (on, beat) = (score.onsets.unwrap(), score.beats.unwrap());
        eprintln!(
            "{name}: onsets P {:.3} R {:.3} F {:.3}; beats F {:.3} ({} of {})",
            on.precision, on.recall, on.f_measure, beat.f_measure, beat.estimated, beat.reference
        );
        assert!(
            on.f_measure >= onset_target,
            "{name}: onset F {:.3} < {onset_target}",
            on.f_measure
        );
        assert!(
            beat.f_measure >= beat_target,
            "{name}: beat F {:.3} < {beat_target}",
            beat.f_measure
        );
    }
}

/// Renders a generated song, writes it as a 16-bit WAV, decodes and analyses the file, and scores its beats:
/// (overall, every 15 s window).
fn beat_scores(
    plan: &testsong::SongPlan,
) -> (
    testsong::GeneratedSong,
    MusicAnalysis,
    eval::Score,
    Vec<(f64, eval::Score)>,
) {
    let song = testsong::render(plan, 44_100);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("song.wav");
    write_wav(&path, song.rate, std::slice::from_ref(&song.mono), Format::I16);
    let a = no_cache(&path).unwrap();
    assert_well_formed(&a);
    let overall = eval::f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW);
    let end = song.mono.len() as f64 / song.rate as f64;
    let windows = eval::windowed_f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW, 15.0, end);
    (song, a, overall, windows)
}

/// The hard generated songs (tempo steps of +-15%, rubato, a ramp, a 4 s break with a new phase after it, drums
/// out, pads only): beat F(70 ms) >= 0.97 overall and >= 0.9 in every 15 s window, and no beats in the break.
/// The seeds and tempi were chosen after the tracker was written.
#[test]
fn hard_generated_songs_keep_the_beat_in_every_window() {
    for (seed, bpm) in [(31, 100.0), (1009, 124.0), (4477, 86.0)] {
        let (song, a, overall, windows) = beat_scores(&testsong::hard_plan(seed, bpm));
        let report: Vec<String> = windows
            .iter()
            .map(|(t, s)| format!("{t:.0}s {:.3}", s.f_measure))
            .collect();
        eprintln!(
            "hard seed {seed} {bpm} BPM: beat F {:.3}; windows {report:?}",
            overall.f_measure
        );
        assert!(
            overall.f_measure >= 0.97,
            "seed {seed}: beat F {:.3}",
            overall.f_measure
        );
        for (t, s) in &windows {
            assert!(s.f_measure >= 0.9, "seed {seed}: window at {t} s: {s:?}");
        }
        for (from, to) in &song.breaks {
            let inside: Vec<&f64> = a.beats.iter().filter(|b| **b > from + 0.1 && **b < to - 0.1).collect();
            assert!(
                inside.is_empty(),
                "seed {seed}: beats in the break {from}-{to}: {inside:?}"
            );
        }
    }
}

/// Slow songs in 4/4 keep their own tempo rather than their eighths': kick and bass on every beat, hi-hats and a
/// melody on eighths (steady, and the hard song's steps, break and textures), and the soft voices with their bowed
/// bass. Songs like these (hard 70-74, steady 74-78, soft 62 BPM) were tracked at twice their tempo (beat F
/// 0.65-0.76) before the bass register had its say in the tempogram (`TempoParams::bass_weight`); hard 72 here
/// scored 0.763. Beat F(70 ms) >= 0.97 overall and >= 0.9 in every 15 s window; seeds
/// and tempi chosen after the change.
#[test]
fn slow_songs_are_tracked_at_their_own_tempo() {
    let cases = [
        ("hard 72 BPM, seed 4242", testsong::hard_plan(4242, 72.0)),
        (
            "steady 4/4 76 BPM, seed 4243",
            testsong::meter_plan(4243, testsong::Meter::FourFour, 76.0, true),
        ),
        ("soft 64 BPM, seed 4244", testsong::soft_plan(4244, 64.0)),
    ];
    for (name, plan) in cases {
        let (_, _, overall, windows) = beat_scores(&plan);
        let report: Vec<String> = windows
            .iter()
            .map(|(t, s)| format!("{t:.0}s {:.3}", s.f_measure))
            .collect();
        eprintln!("{name}: beat F {:.3}; windows {report:?}", overall.f_measure);
        assert!(overall.f_measure >= 0.97, "{name}: beat F {:.3}", overall.f_measure);
        for (t, s) in &windows {
            assert!(s.f_measure >= 0.9, "{name}: window at {t} s: {s:?}");
        }
    }
}

/// Where the song is steady noise alone (before its first note and after its last has died away), nothing is
/// found: no onset and no beat, so the last 15 s window keeps F >= 0.9. Each of these songs (seeds chosen after the
/// tracker was written) had a "rise" in its noise picked as an onset, which kept the music "playing" and added
/// beats past its end, before onsets were held to the noise floor (`PeakParams::floor_margin_db`).
#[test]
fn nothing_is_found_where_only_noise_sounds() {
    use leafsong::audio::testsong::Meter;
    for (name, plan) in [
        ("soft 116 BPM, seed 271828", testsong::soft_plan(271_828, 116.0)),
        ("soft 84 BPM, seed 8675309", testsong::soft_plan(8_675_309, 84.0)),
        (
            "3/4 132 BPM, seed 65537",
            testsong::meter_plan(65_537, Meter::ThreeFour, 132.0, true),
        ),
        ("hard 128 BPM, seed 8191", testsong::hard_plan(8191, 128.0)),
    ] {
        let (song, a, overall, windows) = beat_scores(&plan);
        let (first, last) = (song.beats[0], song.beats[song.beats.len() - 1]);
        let outside: Vec<&f64> = a
            .beats
            .iter()
            .filter(|b| **b < first - eval::BEAT_WINDOW || **b > last + eval::BEAT_WINDOW)
            .collect();
        assert!(
            outside.is_empty(),
            "{name}: beats outside the music ({first:.3}-{last:.3} s): {outside:?}"
        );
        let (first, last) = (song.onsets[0], song.onsets[song.onsets.len() - 1]);
        let stray: Vec<f64> = a
            .onsets
            .iter()
            .map(|o| o.time)
            .filter(|t| *t < first - eval::ONSET_WINDOW || *t > last + eval::ONSET_WINDOW)
            .collect();
        assert!(
            stray.is_empty(),
            "{name}: onsets outside the music ({first:.3}-{last:.3} s): {stray:?}"
        );
        assert!(overall.f_measure >= 0.97, "{name}: beat F {:.3}", overall.f_measure);
        for (t, s) in &windows {
            assert!(s.f_measure >= 0.9, "{name}: window at {t} s: {s:?}");
        }
    }
}

/// Soft attacks (issue 16's onset goal): the soft-voice songs (legato strings and flute with vibrato and 80-200 ms or
/// 40-100 ms attacks, swelling pads, a bowed bass, drums in some sections only, +-15 ms jitter, noise), written as
/// 16-bit WAV files and decoded: onset F(50 ms) >= 0.85. Seeds and tempi chosen after the slow flux was written.
#[test]
fn soft_attacks_are_found_on_generated_songs() {
    for (seed, bpm) in [(271, 88.0), (3301, 124.0)] {
        let song = testsong::render(&testsong::soft_plan(seed, bpm), 44_100);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("soft.wav");
        write_wav(&path, song.rate, std::slice::from_ref(&song.mono), Format::I16);
        let a = no_cache(&path).unwrap();
        assert_well_formed(&a);
        let on = eval::f_measure(&song.onsets, &a.onset_times(), eval::ONSET_WINDOW);
        eprintln!(
            "soft seed {seed} {bpm} BPM: onsets P {:.3} R {:.3} F {:.3} ({} of {})",
            on.precision, on.recall, on.f_measure, on.estimated, on.reference
        );
        assert!(on.f_measure >= 0.85, "soft seed {seed}: {on:?}");
    }
}

/// Downbeats and metre on generated songs in 3/4, 4/4 and 6/8, with accented downbeats and with downbeats that are
/// no louder than the other beats (only the chord changes): downbeat F(70 ms) >= 0.9 and the right metre. Also the
/// hard songs (tempo steps, a break, texture changes) and a soft one. Seeds chosen after the code was written.
#[test]
fn downbeats_and_meter_on_generated_songs() {
    use testsong::Meter as M;
    let mut cases = Vec::new();
    for (seed, meter, name, bpm) in [
        (58, M::ThreeFour, "3/4", 138.0),
        (913, M::FourFour, "4/4", 96.0),
        (2207, M::SixEight, "6/8", 88.0),
    ] {
        for accented in [true, false] {
            cases.push((
                format!("{name} seed {seed} accented {accented}"),
                testsong::meter_plan(seed, meter, bpm, accented),
                name,
            ));
        }
    }
    cases.push(("hard seed 31".into(), testsong::hard_plan(31, 100.0), "4/4"));
    // Legato strings whose chords barely move while the kick falls on beats 1 and 3: bars of two beats for its first
    // 23 s until the bar length was made the piece's (downbeat F 0.682 before).
    cases.push(("soft seed 8191".into(), testsong::soft_plan(8191, 84.0), "4/4"));
    // Chords anticipated by half a beat (the change before the bar line), no accents.
    for (seed, meter, name, bpm) in [(612, M::FourFour, "4/4", 112.0), (8080, M::ThreeFour, "3/4", 120.0)] {
        let plan = testsong::SongPlan {
            anticipated: true,
            ..testsong::meter_plan(seed, meter, bpm, false)
        };
        cases.push((format!("{name} seed {seed} anticipated"), plan, name));
    }
    for (label, plan, meter) in cases {
        let (song, a, _, _) = beat_scores(&plan);
        let down = eval::f_measure(&song.downbeats, &a.downbeats, eval::BEAT_WINDOW);
        let got = a.meter.map(|m| m.to_string());
        eprintln!(
            "{label}: downbeat F {:.3} ({} of {}), meter {got:?}",
            down.f_measure, down.estimated, down.reference
        );
        assert!(down.f_measure >= 0.9, "{label}: {down:?}");
        assert_eq!(got.as_deref(), Some(meter), "{label}");
        assert!(a.downbeats.iter().all(|d| a.beats.contains(d)), "{label}");
    }
}

/// The madmom sample's annotated beats are at about 88 BPM, where the tracker alone reads 117 (see docs/audio.md);
/// `--tempo-hint 88`, a user who knows the tempo, brings the beats onto the annotation.
#[test]
fn a_tempo_hint_puts_the_beats_on_the_known_level() {
    let Some(data) = shared_data("") else {
        return;
    };
    let wav = data.join("madmom-sample/sample.wav");
    let truth = eval::read_annotations(&data.join("madmom-sample/sample.beats")).unwrap();
    let score = |extra: &[&str]| {
        let mut args = vec!["analyze", wav.to_str().unwrap(), "--json", "--no-cache"];
        args.extend_from_slice(extra);
        let out = common::leafsong(&args, Path::new("."));
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let beats: Vec<f64> = v["beats_s"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_f64().unwrap())
            .collect();
        eval::f_measure(&truth, &beats, eval::BEAT_WINDOW).f_measure
    };
    let (plain, hinted) = (score(&[]), score(&["--tempo-hint", "88"]));
    eprintln!("madmom sample beat F: {plain:.3} without a hint, {hinted:.3} with --tempo-hint 88");
    assert!(hinted >= 0.9, "{hinted}");
}

#[test]
fn decodes_the_madmom_stereo_flac() {
    let Some(data) = shared_data("") else {
        eprintln!("skipped the shared FLAC: ../shared/data is absent");
        return;
    };
    let a = no_cache(&data.join("madmom-sample/stereo_sample.flac")).unwrap();
    assert_eq!((a.sample_rate, a.channels), (44_100, 2));
    assert!((a.duration - 182_919.0 / 44_100.0).abs() < 1e-9, "{}", a.duration);
    assert!(!a.onsets.is_empty());
    assert_well_formed(&a);
}

#[test]
fn synthetic_song_is_found_exactly() {
    let song = testsong::song(44_100, 20.0, 100.0, 100.0);
    let a = audio::analyze_samples(&song.mono(), 44_100, &AnalysisParams::default()).unwrap();
    assert_well_formed(&a);
    let onsets = eval::f_measure(&song.onsets, &a.onset_times(), eval::ONSET_WINDOW);
    let beats = eval::f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW);
    assert!(onsets.f_measure >= 0.95, "{onsets:?}");
    assert!(beats.f_measure >= 0.98, "{beats:?}");
    let bpm = a.tempo_bpm().unwrap();
    assert!((bpm - 100.0).abs() < 2.0, "{bpm}");
}

#[test]
fn a_tempo_ramp_is_followed() {
    let song = testsong::song(22_050, 40.0, 90.0, 135.0);
    let a = audio::analyze_samples(&song.mono(), 22_050, &AnalysisParams::default()).unwrap();
    let beats = eval::f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW);
    assert!(beats.f_measure >= 0.95, "{beats:?}");
    let first = a.tempo.iter().find(|p| p.time > 5.0).unwrap().bpm;
    let last = a.tempo.iter().rev().find(|p| p.time < 35.0).unwrap().bpm;
    assert!(first < 105.0 && last > 120.0, "{first} -> {last}");
}

#[test]
fn multichannel_96k_gives_the_beats_of_its_44k_stereo_downmix() {
    let dir = tempfile::tempdir().unwrap();
    let seconds = 16.0;
    let hi = testsong::song(96_000, seconds, 104.0, 104.0);
    let hi_path = dir.path().join("six.wav");
    write_wav(&hi_path, 96_000, &hi.stems, Format::I24);
    // The stereo downmix of the same music at 44.1 kHz: L = mean of stems 0-2, R = mean of stems 3-5, so the mean
    // of L and R is the mean of the six.
    let lo = testsong::song(44_100, seconds, 104.0, 104.0);
    let mix = |range: std::ops::Range<usize>| -> Vec<f32> {
        (0..lo.stems[0].len())
            .map(|i| range.clone().map(|c| lo.stems[c][i]).sum::<f32>() / 3.0)
            .collect()
    };
    let lo_path = dir.path().join("stereo.wav");
    write_wav(&lo_path, 44_100, &[mix(0..3), mix(3..6)], Format::I16);

    let a = no_cache(&hi_path).unwrap();
    let b = no_cache(&lo_path).unwrap();
    assert_eq!((a.sample_rate, a.channels), (96_000, 6));
    assert_eq!((b.sample_rate, b.channels), (44_100, 2));
    assert!((a.duration - b.duration).abs() < 1e-4);
    // The same beats, to the envelope frame (5 ms).
    assert_same_beats(&a.beats, &b.beats, a.hop + 1e-9);
    assert_eq!(a.onsets.len(), b.onsets.len());
    let on = eval::f_measure(&b.onset_times(), &a.onset_times(), 0.006);
    assert_eq!(on.matched, a.onsets.len(), "{on:?}");
    let beats = eval::f_measure(&hi.beats, &a.beats, eval::BEAT_WINDOW);
    assert!(beats.f_measure >= 0.98, "{beats:?}");
}

#[test]
fn every_rate_and_channel_count_is_analysed() {
    let dir = tempfile::tempdir().unwrap();
    let reference = {
        let s = testsong::song(44_100, 10.0, 112.0, 112.0);
        audio::analyze_samples(&s.mono(), 44_100, &AnalysisParams::default()).unwrap()
    };
    for (rate, channels, format) in [
        (8_000u32, 1usize, Format::I16),
        (11_025, 2, Format::I16),
        (22_050, 3, Format::F32),
        (48_000, 4, Format::I24),
        (88_200, 5, Format::I16),
        (192_000, 8, Format::F32),
    ] {
        let song = testsong::song(rate, 10.0, 112.0, 112.0);
        let mono = song.mono();
        // The same mono signal in every channel.
        let path = dir.path().join(format!("{rate}-{channels}.wav"));
        write_wav(&path, rate, &vec![mono.clone(); channels], format);
        let a = no_cache(&path).unwrap_or_else(|e| panic!("{rate} Hz x {channels}: {e}"));
        assert_eq!((a.sample_rate, a.channels as usize), (rate, channels));
        assert!((a.duration - 10.0).abs() < 1.0 / rate as f64 + 1e-9);
        assert_well_formed(&a);
        let beats = eval::f_measure(&song.beats, &a.beats, eval::BEAT_WINDOW);
        assert!(beats.f_measure >= 0.95, "{rate} Hz: {beats:?}");
        if rate >= 32_000 {
            // Full band (the song has nothing above 16 kHz): the beats of the 44.1 kHz analysis, to 10 ms.
            assert_same_beats(&a.beats, &reference.beats, 0.0101);
        }
    }
}

#[test]
fn a_file_and_its_samples_give_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let song = testsong::song(44_100, 6.0, 120.0, 120.0);
    let mono = song.mono();
    let path = dir.path().join("mono.wav");
    write_wav(&path, 44_100, std::slice::from_ref(&mono), Format::F32);
    let from_file = no_cache(&path).unwrap();
    let from_samples = audio::analyze_samples(&mono, 44_100, &AnalysisParams::default()).unwrap();
    assert_eq!(from_file, from_samples);
    assert_eq!(from_file, no_cache(&path).unwrap());
}

#[test]
fn compressed_formats_give_the_wav_s_beats() {
    let dir = tempfile::tempdir().unwrap();
    let song = testsong::song(44_100, 12.0, 110.0, 110.0);
    let mono = song.mono();
    let wav = dir.path().join("song.wav");
    write_wav(&wav, 44_100, &[mono.clone(), mono], Format::I16);
    let reference = no_cache(&wav).unwrap();
    let encoders: [(&str, &str, &[&str]); 3] = [
        ("flac", "flac", &["--silent", "-o"]),
        ("lame", "mp3", &["--quiet", "-b", "192"]),
        ("oggenc", "ogg", &["--quiet", "-q", "6", "-o"]),
    ];
    for (tool, ext, flags) in encoders {
        let out = dir.path().join(format!("song.{ext}"));
        let mut cmd = Command::new(tool);
        cmd.args(flags);
        // lame takes `in out`; flac and oggenc take `-o out in`.
        if tool == "lame" {
            cmd.arg(&wav).arg(&out);
        } else {
            cmd.arg(&out).arg(&wav);
        }
        match cmd.status() {
            Ok(s) if s.success() => {}
            _ => {
                missing(&format!("`{tool}` (for {ext}; .ci/run installs it)"));
                continue;
            }
        }
        let a = no_cache(&out).unwrap_or_else(|e| panic!("{ext}: {e}"));
        assert_eq!((a.sample_rate, a.channels), (44_100, 2), "{ext}");
        assert!((a.duration - 12.0).abs() < 0.03, "{ext}: {}", a.duration);
        // Lossy codecs move transients by a frame or two at most (gapless trimming removes the encoder delay).
        let tolerance = if ext == "flac" { 1e-9 } else { 0.0101 };
        assert_same_beats(&a.beats, &reference.beats, tolerance);
    }
}

#[test]
fn bad_input_is_an_error_or_an_empty_result_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    let empty = d.join("empty.wav");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(no_cache(&empty), Err(AudioError::Empty)));
    // The cache path (hashing first) says the same.
    let cached = audio::analyze(
        &empty,
        &AnalyzeOptions {
            cache: CachePolicy::Dir(d.join("cache")),
            ..Default::default()
        },
    );
    assert!(matches!(cached, Err(AudioError::Empty)));

    let missing = no_cache(&d.join("missing.wav")).unwrap_err();
    assert!(matches!(missing, AudioError::Io(_)), "{missing}");

    // A WAV cut in the middle of its samples: the part that is there.
    let song = testsong::song(44_100, 4.0, 120.0, 120.0);
    let full = d.join("full.wav");
    write_wav(&full, 44_100, std::slice::from_ref(&song.mono()), Format::I16);
    let bytes = std::fs::read(&full).unwrap();
    let cut = d.join("cut.wav");
    std::fs::write(&cut, &bytes[..44 + 2 * 44_100 + 1]).unwrap();
    let a = no_cache(&cut).unwrap();
    assert!((a.duration - 1.0).abs() < 0.01, "{}", a.duration);
    assert_well_formed(&a);
    // Cut inside the header: not audio.
    let header = d.join("header.wav");
    std::fs::write(&header, &bytes[..30]).unwrap();
    let e = no_cache(&header).unwrap_err();
    assert!(
        matches!(
            e,
            AudioError::Unsupported(_) | AudioError::NoTrack(_) | AudioError::Decode(_)
        ),
        "{e}"
    );

    // Random bytes named .mp3 (and .wav, .flac, .ogg, and no extension).
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let noise: Vec<u8> = (0..65_536)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect();
    for name in ["random.mp3", "random.wav", "random.flac", "random.ogg", "random"] {
        let p = d.join(name);
        std::fs::write(&p, &noise).unwrap();
        match no_cache(&p) {
            Ok(a) => assert_well_formed(&a),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }

    // A 0.1 s clip: a well-formed, nearly empty result.
    let clip = d.join("clip.wav");
    write_wav(
        &clip,
        44_100,
        &[song.mono()[22_000..22_000 + 4_410].to_vec()],
        Format::I16,
    );
    let a = no_cache(&clip).unwrap();
    assert!((a.duration - 0.1).abs() < 1e-9);
    assert_well_formed(&a);
    assert!(a.beats.len() <= 1, "{:?}", a.beats);

    // A valid WAV without samples: an empty analysis.
    let no_samples = d.join("no-samples.wav");
    write_wav(&no_samples, 44_100, &[vec![]], Format::I16);
    let a = no_cache(&no_samples).unwrap();
    assert_eq!(a.duration, 0.0);
    assert!(a.onset_envelope.is_empty() && a.onsets.is_empty() && a.beats.is_empty());
    assert_well_formed(&a);

    // Digital silence: nothing at all.
    let silence = d.join("silence.wav");
    write_wav(
        &silence,
        48_000,
        &[vec![0.0; 5 * 48_000], vec![0.0; 5 * 48_000]],
        Format::I16,
    );
    let a = no_cache(&silence).unwrap();
    assert_well_formed(&a);
    assert!(a.onsets.is_empty() && a.beats.is_empty() && a.tempo.is_empty());
    assert_eq!(a.tempo_bpm(), None);
    assert!(a.onset_envelope.iter().all(|v| *v == 0.0));

    // Outside 8-192 kHz.
    let slow = d.join("4k.wav");
    write_wav(&slow, 4_000, &[vec![0.1; 4_000]], Format::I16);
    assert!(matches!(no_cache(&slow), Err(AudioError::SampleRate(4_000))));

    // Not-a-number samples in a float file, and in memory.
    let nan = d.join("nan.wav");
    let mut samples = vec![0.0f32; 1_000];
    samples[500] = f32::NAN;
    write_wav(&nan, 44_100, &[samples.clone()], Format::F32);
    assert!(matches!(no_cache(&nan), Err(AudioError::NonFinite(500))));
    assert!(matches!(
        audio::analyze_samples(&samples, 44_100, &AnalysisParams::default()),
        Err(AudioError::NonFinite(500))
    ));
    // Finite but absurd float samples (a float WAV's garbage, as the fuzzer found: one of -2.5e30, whose square
    // overflows f32): a well-formed analysis whose every curve is finite, so it survives the cache's JSON.
    let huge = d.join("huge.wav");
    let mut samples = vec![0.0f32; 8_000];
    samples[11] = -2.5e30;
    samples[4_000] = 3.0e38;
    write_wav(&huge, 8_000, &[samples.clone()], Format::F32);
    for a in [
        no_cache(&huge).unwrap(),
        audio::analyze_samples(&samples, 8_000, &AnalysisParams::default()).unwrap(),
    ] {
        assert_well_formed(&a);
        assert!(a.waveform.rms.iter().all(|v| v.is_finite()), "{:?}", a.waveform.rms);
        let json = serde_json::to_vec(&a).unwrap();
        assert_eq!(serde_json::from_slice::<MusicAnalysis>(&json).unwrap(), a);
    }
    // A WAV header whose sample rate is 0 (as the fuzzer found: symphonia panics on it, and the decoder's panic
    // must come out as an error).
    let zero = d.join("rate0.wav");
    write_wav(&zero, 8_000, &[vec![0.1f32; 800]], Format::F32);
    let mut bytes = std::fs::read(&zero).unwrap();
    bytes[24..28].copy_from_slice(&0u32.to_le_bytes());
    std::fs::write(&zero, &bytes).unwrap();
    assert!(no_cache(&zero).is_err());
    // No samples at all, in memory.
    let a = audio::analyze_samples(&[], 44_100, &AnalysisParams::default()).unwrap();
    assert!(a.onset_envelope.is_empty() && a.beats.is_empty());
}

#[test]
fn the_cache_is_keyed_by_content_and_never_beside_the_audio() {
    let audio_dir = tempfile::tempdir().unwrap();
    let cache_dir = tempfile::tempdir().unwrap();
    let song = testsong::song(44_100, 5.0, 120.0, 120.0);
    let path = audio_dir.path().join("song.wav");
    write_wav(&path, 44_100, std::slice::from_ref(&song.mono()), Format::I16);
    let options = AnalyzeOptions {
        cache: CachePolicy::Dir(cache_dir.path().join("nested")),
        ..AnalyzeOptions::default()
    };

    let (first, outcome) = audio::analyze_cached(&path, &options).unwrap();
    let CacheOutcome::Stored(file) = outcome else {
        panic!("first analysis not stored: {outcome:?}");
    };
    assert!(
        file.starts_with(cache_dir.path()) && file.is_file(),
        "{}",
        file.display()
    );
    let (second, outcome) = audio::analyze_cached(&path, &options).unwrap();
    assert_eq!(outcome, CacheOutcome::Hit(file.clone()));
    assert_eq!(first, second);
    // Nothing was written beside the audio.
    let beside: Vec<_> = std::fs::read_dir(audio_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(beside, vec![std::ffi::OsString::from("song.wav")]);

    // A hit really reads the file: an edited cache entry comes back as edited.
    let mut cached: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    cached["duration"] = serde_json::json!(123.5);
    std::fs::write(&file, serde_json::to_vec(&cached).unwrap()).unwrap();
    assert_eq!(audio::analyze(&path, &options).unwrap().duration, 123.5);

    // The key is the content: a copy elsewhere hits, a changed file misses.
    let copy = audio_dir.path().join("copy.wav");
    std::fs::copy(&path, &copy).unwrap();
    assert_eq!(
        audio::analyze_cached(&copy, &options).unwrap().1,
        CacheOutcome::Hit(file.clone())
    );
    let mut bytes = std::fs::read(&path).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&copy, &bytes).unwrap();
    assert!(matches!(audio::analyze_cached(&copy, &options).unwrap().1, CacheOutcome::Stored(f) if f != file));

    // Other parameters, another entry.
    let mut other = options.clone();
    other.params.peaks.threshold = 2.0;
    assert!(matches!(audio::analyze_cached(&path, &other).unwrap().1, CacheOutcome::Stored(f) if f != file));

    // A damaged cache entry is a miss, and is rewritten.
    std::fs::write(&file, b"{ not json").unwrap();
    let (again, outcome) = audio::analyze_cached(&path, &options).unwrap();
    assert_eq!(outcome, CacheOutcome::Stored(file.clone()));
    assert_eq!(again, first);
    // Off means off.
    let off = AnalyzeOptions {
        cache: CachePolicy::Off,
        ..AnalyzeOptions::default()
    };
    assert_eq!(audio::analyze_cached(&path, &off).unwrap().1, CacheOutcome::Off);
}

#[test]
fn analyze_command_prints_the_json_contract_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let song = testsong::song(44_100, 8.0, 120.0, 120.0);
    let path = dir.path().join("song.wav");
    write_wav(&path, 44_100, std::slice::from_ref(&song.mono()), Format::I16);
    let cache = dir.path().join("cache");
    let png = dir.path().join("chart.png");
    let args = [
        "analyze",
        path.to_str().unwrap(),
        "--json",
        "--cache-dir",
        cache.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ];
    let out = common::leafsong(&args, Path::new("."));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "bands",
            "beats_s",
            "downbeats_s",
            "duration_s",
            "fps",
            "loudness",
            "meter",
            "onset_strength",
            "onsets_s",
            "sections",
            "tempo_bpm",
            "tempo_curve"
        ]
    );
    // The sections cover the song in order, each labelled.
    let sections = v["sections"].as_array().unwrap();
    assert!(!sections.is_empty());
    assert_eq!(sections[0]["start_s"].as_f64(), Some(0.0));
    assert!(sections.windows(2).all(|w| w[0]["end_s"] == w[1]["start_s"]));
    assert!(sections.iter().all(|s| matches!(
        s["label"].as_str(),
        Some("intro" | "verse" | "chorus" | "break" | "outro")
    )));
    // 30 frames a second of curves, for 8 s.
    assert_eq!(v["fps"].as_f64(), Some(30.0));
    assert_eq!(v["loudness"].as_array().unwrap().len(), 240);
    assert_eq!(v["onset_strength"].as_array().unwrap().len(), 240);
    let bands = v["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 4);
    assert!(bands.iter().all(|b| b["values"].as_array().unwrap().len() == 240));
    let curve = v["tempo_curve"].as_array().unwrap();
    assert!(curve.len() >= 10);
    assert!(
        curve.iter().all(|p| (p[1].as_f64().unwrap() - 120.0).abs() < 3.0),
        "{curve:?}"
    );
    // Four bars are too few to tell 4/4 from 2/4 here (it reads 2/4); the metre itself is tested on longer songs.
    assert!(matches!(v["meter"].as_str(), Some("2/4" | "4/4")), "{}", v["meter"]);
    let beats_s = v["beats_s"].as_array().unwrap();
    assert!(v["downbeats_s"].as_array().unwrap().iter().all(|d| beats_s.contains(d)));
    assert_eq!(v["duration_s"].as_f64().unwrap(), 8.0);
    assert!((v["tempo_bpm"].as_f64().unwrap() - 120.0).abs() < 2.0);
    let beats: Vec<f64> = v["beats_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_f64().unwrap())
        .collect();
    assert!(eval::f_measure(&song.beats, &beats, eval::BEAT_WINDOW).f_measure >= 0.95);
    assert!(v["onsets_s"].as_array().unwrap().len() >= 20);
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    assert!(std::fs::read_dir(&cache).unwrap().count() == 1);
    // The second run reads the cache and prints the same bytes.
    assert_eq!(common::leafsong(&args, Path::new(".")).stdout, out.stdout);

    // The summary, without the cache.
    let out = common::leafsong(&["analyze", path.to_str().unwrap(), "--no-cache"], Path::new("."));
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("BPM") && text.contains("cache: off"), "{text}");

    // Silence: tempo_bpm is null, the lists empty.
    let silence = dir.path().join("silence.wav");
    write_wav(&silence, 44_100, &[vec![0.0; 44_100]], Format::I16);
    let out = common::leafsong(
        &["analyze", silence.to_str().unwrap(), "--json", "--no-cache"],
        Path::new("."),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["tempo_bpm"].is_null() && v["beats_s"].as_array().unwrap().is_empty());
}

/// `--format csv` and `--format audacity`, `--fps`, `--meter` and `--tempo-hint` on a generated song in 3/4.
#[test]
fn analyze_command_writes_csv_and_audacity_labels() {
    let dir = tempfile::tempdir().unwrap();
    let song = testsong::render(
        &testsong::meter_plan(77, testsong::Meter::ThreeFour, 126.0, false),
        44_100,
    );
    let path = dir.path().join("waltz.wav");
    write_wav(&path, 44_100, std::slice::from_ref(&song.mono), Format::I16);
    let p = path.to_str().unwrap();
    let duration = song.mono.len() as f64 / 44_100.0;

    let out = common::leafsong(
        &["analyze", p, "--no-cache", "--format", "csv", "--fps", "24"],
        Path::new("."),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["frame", "time_s", "loudness_db"]);
    assert_eq!(
        header[header.len() - 4..],
        ["onset_strength", "beat", "downbeat", "onset"]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), (duration * 24.0).ceil() as usize);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let downbeat_frames = rows.iter().filter(|r| r[column("downbeat")] == 1.0).count();
    assert!(downbeat_frames.abs_diff(song.downbeats.len()) <= 1, "{downbeat_frames}");
    // The loudness is low in the lead-in (background noise only) and high in the music.
    assert!(
        rows[2][2] < -40.0 && rows[240][2] > -30.0,
        "{:?} {:?}",
        rows[2],
        rows[240]
    );

    let out = common::leafsong(&["analyze", p, "--no-cache", "--format", "audacity"], Path::new("."));
    let text = String::from_utf8(out.stdout).unwrap();
    let labels: Vec<Vec<&str>> = text.lines().map(|l| l.split('\t').collect()).collect();
    assert!(labels.iter().all(|l| l.len() == 3 && l[0] == l[1]));
    let ones = labels.iter().filter(|l| l[2] == "1").count();
    assert!(
        ones.abs_diff(song.downbeats.len()) <= 1
            && labels.iter().any(|l| l[2] == "3")
            && !labels.iter().any(|l| l[2] == "4")
    );
    let out = common::leafsong(
        &[
            "analyze",
            p,
            "--no-cache",
            "--format",
            "audacity",
            "--labels",
            "downbeats",
        ],
        Path::new("."),
    );
    let downs: Vec<f64> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split('\t').next().unwrap().parse().unwrap())
        .collect();
    assert!(eval::f_measure(&song.downbeats, &downs, eval::BEAT_WINDOW).f_measure >= 0.9);

    // --meter 4 imposes four-beat bars; --tempo-hint is accepted in range and refused outside it.
    let out = common::leafsong(
        &[
            "analyze",
            p,
            "--no-cache",
            "--json",
            "--meter",
            "4",
            "--tempo-hint",
            "126",
        ],
        Path::new("."),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["meter"].as_str(), Some("4/4"));
    let beats: Vec<f64> = v["beats_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_f64().unwrap())
        .collect();
    assert!(eval::f_measure(&song.beats, &beats, eval::BEAT_WINDOW).f_measure >= 0.95);
    let out = common::leafsong(
        &["analyze", p, "--no-cache", "--json", "--tempo-hint", "900"],
        Path::new("."),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tempo-hint"));
}

#[test]
fn analyze_command_exits_2_on_bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.wav");
    std::fs::write(&empty, b"").unwrap();
    let junk = dir.path().join("junk.mp3");
    std::fs::write(&junk, b"this is not an mp3 file at all, just some text").unwrap();
    let missing = dir.path().join("missing.flac");
    for p in [&empty, &junk, &missing] {
        let out = common::leafsong(
            &["analyze", p.to_str().unwrap(), "--json", "--no-cache"],
            Path::new("."),
        );
        assert_eq!(out.status.code(), Some(2), "{}", p.display());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(p.to_str().unwrap()), "{err}");
        assert!(out.stdout.is_empty());
    }
}
