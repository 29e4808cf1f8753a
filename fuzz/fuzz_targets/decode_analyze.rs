//! Decode + analysis on arbitrary bytes: never a panic, and every result well-formed.
//!
//! The first byte picks the mode: a file with an extension hint (none, wav, mp3, flac, ogg), or the rest read as
//! raw 16-bit samples at a rate chosen by the second byte, straight into the analysis.

#![no_main]

use leafsong::audio::{self, AnalysisParams, MusicAnalysis};
use libfuzzer_sys::fuzz_target;

fn check(a: &MusicAnalysis) {
    let end = a.duration + a.hop;
    assert!(a.duration.is_finite() && a.duration >= 0.0);
    assert!(a.onset_envelope.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(a.onsets.windows(2).all(|w| w[0].time < w[1].time));
    assert!(
        a.onsets
            .iter()
            .all(|o| (0.0..=end).contains(&o.time) && o.strength.is_finite())
    );
    assert!(a.beats.windows(2).all(|w| w[0] < w[1]));
    assert!(a.beats.iter().all(|b| (0.0..=end).contains(b)));
    assert!(a.downbeats.windows(2).all(|w| w[0] < w[1]));
    assert!(a.downbeats.iter().all(|d| a.beats.contains(d)));
    assert!(a.bands.values.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
    assert!(a.tempo.iter().all(|p| p.bpm.is_finite() && p.bpm > 0.0));
    assert!(a.waveform.min.iter().zip(&a.waveform.max).all(|(lo, hi)| lo <= hi));
    // The result survives the cache's round trip.
    let json = serde_json::to_vec(a).expect("serializable");
    let back: MusicAnalysis = serde_json::from_slice(&json).expect("deserializable");
    assert_eq!(&back, a);
}

/// libfuzzer-sys's panic hook aborts on every panic, even one that is caught. The decoder's panics are caught
/// inside `leafsong::audio` by design (symphonia on a hostile file, e.g. a WAV whose sample rate is 0, comes out as
/// an `AudioError`), so the default hook comes back once: a caught panic is then a message, and a panic that leaves
/// the target still aborts (libfuzzer-sys's wrapper catches it and aborts itself).
static DEFAULT_HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    DEFAULT_HOOK.call_once(|| drop(std::panic::take_hook()));
    let params = AnalysisParams::default();
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    match mode % 6 {
        5 => {
            let Some((&r, pcm)) = rest.split_first() else {
                return;
            };
            let rates = [8_000, 11_025, 16_000, 22_050, 44_100, 48_000, 96_000, 192_000];
            let rate = rates[r as usize % rates.len()];
            let samples: Vec<f32> = pcm
                .chunks_exact(2)
                .map(|b| i16::from_le_bytes([b[0], b[1]]) as f32 / 32768.0)
                .collect();
            if let Ok(a) = audio::analyze_samples(&samples, rate, &params) {
                check(&a);
            }
        }
        m => {
            let hint = [None, Some("wav"), Some("mp3"), Some("flac"), Some("ogg")][m as usize];
            if let Ok(a) = audio::analyze_media(std::io::Cursor::new(rest.to_vec()), hint, &params) {
                check(&a);
            }
        }
    }
});
