//! Frame features besides the onset strength, from the same STFT magnitudes: a chromagram and a low-band flux for
//! the downbeats ([`super::downbeats`]), and a few band levels for editors and scenes.
//!
//! - Chroma: the log-compressed magnitude log10(1 + |X|) of every bin between 200 Hz and 4 kHz, summed by pitch
//!   class (the nearest equal-tempered semitone to A4 = 440 Hz), averaged over each 20 ms bucket (from every second
//!   frame: 10 ms apart, 46 ms long).
//! - Low-band flux: SuperFlux's positive log difference two frames back, on the bins below 120 Hz only (kick and
//!   low bass, where a bar's first beat is often marked: Durand et al., "Robust downbeat tracking using an ensemble of
//!   convolutional networks", IEEE/ACM TASLP 2017, use such a low-frequency feature stream).
//! - Bass flux: the same difference on the bins from 30 to 250 Hz (kick and bass-note fundamentals), for the
//!   beats' phase ([`super::phase`]).
//! - Bands: log10(1 + sum |X|) over four bands (below 200 Hz, 200-800 Hz, 800 Hz-3.2 kHz, above 3.2 kHz), averaged
//!   over each bucket (the same frames) and scaled so each band's loudest bucket is 1.

use serde::{Deserialize, Serialize};

use super::onset::log10;

/// Buckets per second of the chroma and band levels (the waveform overview's rate).
pub const FEATURE_RATE: f64 = 50.0;

/// Upper edge of the low band of the downbeat accent, Hz: the kick's fundamental and the low bass, below a snare's
/// lowest partials (about 150-200 Hz).
pub const LOW_HZ: f64 = 120.0;

/// The bass band of the beats' phase cue, Hz: the kick's fundamental and the bass notes' (E1 41 Hz to about B3
/// 247 Hz), above rumble and below the chords' and snare's main partials.
pub const BASS_HZ: (f64, f64) = (30.0, 250.0);

/// The band edges in Hz (the last band runs to the Nyquist frequency).
pub const BAND_EDGES_HZ: [f64; 4] = [0.0, 200.0, 800.0, 3200.0];

/// Band levels over time, for editors and scenes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Bands {
    /// Buckets per second.
    pub rate: f64,
    /// Lower edge of each band, Hz (each band runs to the next edge, the last to the Nyquist frequency).
    pub edges_hz: Vec<f64>,
    /// Per band, its level per bucket in 0..1 (log10(1 + summed magnitude), over the band's loudest bucket).
    pub values: Vec<Vec<f32>>,
}

/// The streaming feature extractor, fed one magnitude frame at a time.
pub(crate) struct Features {
    fps: f64,
    frames_per_bucket: usize,
    /// Chroma and band levels are taken from every `stride`-th frame.
    stride: usize,
    /// Frames summed into the current bucket.
    summed: usize,
    frame: usize,
    /// The chroma's bins, first..first + classes.len(), and the pitch class of each.
    chroma_first: usize,
    classes: Vec<u8>,
    chroma_log: Vec<f32>,
    band_bins: Vec<(usize, usize)>,
    lag: usize,
    /// Bins below [`LOW_HZ`] (0..low_bins) and the bass band's (bass_bins); `low_log` holds both, to the larger.
    low_bins: usize,
    bass_bins: (usize, usize),
    low_history: Vec<Vec<f32>>,
    low_log: Vec<f32>,
    acc_chroma: [f32; 12],
    acc_bands: Vec<f32>,
    pub(crate) chroma: Vec<[f32; 12]>,
    pub(crate) low_flux: Vec<f32>,
    pub(crate) bass_flux: Vec<f32>,
    bands: Vec<Vec<f32>>,
}

impl Features {
    /// For `bins` magnitude bins of a `frame_len`-sample FFT at `rate` Hz, frames at `fps`, the flux `lag` frames
    /// back.
    pub(crate) fn new(bins: usize, frame_len: usize, rate: u32, fps: f64, lag: usize) -> Self {
        let hz = |k: usize| k as f64 * rate as f64 / frame_len as f64;
        let chroma_bins: Vec<usize> = (1..bins).filter(|k| (200.0..4000.0).contains(&hz(*k))).collect();
        let chroma_first = chroma_bins.first().copied().unwrap_or(0);
        let classes: Vec<u8> = chroma_bins
            .iter()
            .map(|&k| (12.0 * (hz(k) / 440.0).log2()).round().rem_euclid(12.0) as u8)
            .collect();
        let low_bins = (0..bins).take_while(|k| hz(*k) < LOW_HZ).count().max(1).min(bins);
        let bass_lo = (0..bins).find(|k| hz(*k) >= BASS_HZ.0).unwrap_or(bins);
        let bass_hi = (0..bins).take_while(|k| hz(*k) < BASS_HZ.1).count().max(bass_lo);
        let logged = low_bins.max(bass_hi);
        let mut band_bins = Vec::new();
        for (i, lo) in BAND_EDGES_HZ.iter().enumerate() {
            let hi = BAND_EDGES_HZ.get(i + 1).copied().unwrap_or(f64::INFINITY);
            let a = (0..bins).find(|k| hz(*k) >= *lo).unwrap_or(bins);
            let b = (0..bins).find(|k| hz(*k) >= hi).unwrap_or(bins);
            band_bins.push((a, b.max(a)));
        }
        let frames_per_bucket = ((fps / FEATURE_RATE).round() as usize).max(1);
        Self {
            fps,
            frames_per_bucket,
            stride: (frames_per_bucket / 2).max(1),
            summed: 0,
            frame: 0,
            chroma_first,
            chroma_log: vec![0.0; classes.len()],
            classes,
            lag: lag.max(1),
            low_bins,
            bass_bins: (bass_lo, bass_hi),
            low_history: vec![vec![0.0; logged]; lag.max(1)],
            low_log: vec![0.0; logged],
            acc_chroma: [0.0; 12],
            acc_bands: vec![0.0; band_bins.len()],
            bands: vec![Vec::new(); band_bins.len()],
            band_bins,
            chroma: Vec::new(),
            low_flux: Vec::new(),
            bass_flux: Vec::new(),
        }
    }

    pub(crate) fn push(&mut self, m: &[f32]) {
        // Chroma and band levels from every `stride`-th frame: frames 10 ms apart still overlap by 78% of their
        // 46 ms, so every sample is seen, at half the cost of all of them (these were a fifth of the increase in
        // analysis time that issue 16 brought).
        if self.frame.is_multiple_of(self.stride) {
            // The logarithms in one contiguous pass (it vectorizes), then summed by pitch class.
            let first = self.chroma_first.min(m.len());
            for (l, v) in self.chroma_log.iter_mut().zip(&m[first..]) {
                *l = log10(1.0 + v);
            }
            for (l, c) in self.chroma_log.iter().zip(&self.classes) {
                self.acc_chroma[*c as usize] += l;
            }
            for (acc, &(a, b)) in self.acc_bands.iter_mut().zip(&self.band_bins) {
                let sum = lane_sum(&m[a.min(m.len())..b.min(m.len())]);
                *acc += log10(1.0 + sum);
            }
            self.summed += 1;
        }
        for (l, v) in self.low_log.iter_mut().zip(m) {
            *l = log10(1.0 + v);
        }
        let slot = self.frame % self.lag;
        let past = &self.low_history[slot];
        let flux = |(a, b): (usize, usize)| -> f32 {
            if self.frame < self.lag {
                return 0.0;
            }
            self.low_log[a..b]
                .iter()
                .zip(&past[a..b])
                .map(|(a, b)| (a - b).max(0.0))
                .sum()
        };
        let (low, bass) = (flux((0, self.low_bins)), flux(self.bass_bins));
        self.low_flux.push(low);
        self.bass_flux.push(bass);
        self.low_history[slot].copy_from_slice(&self.low_log);
        self.frame += 1;
        if self.frame.is_multiple_of(self.frames_per_bucket) {
            self.close_bucket();
        }
    }

    fn close_bucket(&mut self) {
        let k = self.summed.max(1) as f32;
        self.summed = 0;
        self.chroma.push(self.acc_chroma.map(|v| v / k));
        self.acc_chroma = [0.0; 12];
        for (band, acc) in self.bands.iter_mut().zip(self.acc_bands.iter_mut()) {
            band.push(*acc / k);
            *acc = 0.0;
        }
    }

    /// The band levels, each scaled to its loudest bucket.
    pub(crate) fn finish(&mut self) -> Bands {
        if !self.frame.is_multiple_of(self.frames_per_bucket) {
            self.close_bucket();
        }
        let values = self
            .bands
            .iter()
            .map(|b| {
                let top = b.iter().cloned().fold(0.0f32, f32::max);
                b.iter().map(|v| if top > 0.0 { v / top } else { 0.0 }).collect()
            })
            .collect();
        Bands {
            rate: self.fps / self.frames_per_bucket as f64,
            edges_hz: BAND_EDGES_HZ.to_vec(),
            values,
        }
    }

    /// Seconds per chroma bucket.
    pub(crate) fn bucket_s(&self) -> f64 {
        self.frames_per_bucket as f64 / self.fps
    }
}

/// A sum in eight interleaved partial sums (a fixed order, so deterministic, and vectorizable: a plain sum of f32
/// must keep its order and runs one add at a time).
pub(crate) fn lane_sum(v: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let chunks = v.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        for i in 0..8 {
            lanes[i] += c[i];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// The sum of squares, in eight interleaved partial sums.
pub(crate) fn lane_square_sum(v: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let chunks = v.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().map(|x| x * x).sum();
    for c in chunks {
        for i in 0..8 {
            lanes[i] += c[i] * c[i];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_sums_are_sums() {
        let v: Vec<f32> = (0..29).map(|i| i as f32 * 0.5).collect();
        assert_eq!(lane_sum(&v), v.iter().sum::<f32>());
        assert_eq!(lane_square_sum(&v), v.iter().map(|x| x * x).sum::<f32>());
        assert_eq!(lane_sum(&[]), 0.0);
    }
}
