//! Onset strength: SuperFlux (Böck & Widmer, "Maximum filter vibrato suppression for onset detection", DAFx 2013).
//!
//! For each frame t and band b of the log filtered spectrogram L = log10(mul * S + 1):
//!
//! ```text
//! SF(t) = sum_b max(0, L(t, b) - max(L(t - mu, b - 1), L(t - mu, b), L(t - mu, b + 1)))
//! ```
//!
//! The maximum over neighbouring bands of the earlier frame (paper eq. 4-5) keeps vibrato and glides, which move
//! energy between adjacent quarter-tone bands, from reading as new notes; mu frames back (paper eq. 3: the frame
//! where the window has fallen to half its peak) makes soft attacks, which rise over several frames, count fully.
//!
//! A second envelope, the *slow flux*, is the same difference taken `slow_lag` frames back (30 ms at 200 fps)
//! from the same maximum-filtered log spectra. Onsets are picked on it ([`super::peaks`]); the beats keep the
//! 2-frame envelope. Soft attacks (bowed strings, flute, swelling pads: 50-300 ms to full level) rise by little in
//! 10 ms and often not above the frame-to-frame fluctuation of noise, but by several times as much in 30 ms: this
//! is SuperFlux's own reasoning for mu > 1 (a difference over the span of a rising attack, Böck & Widmer 2013,
//! section 2.2; Dixon, "Onset detection revisited", DAFx 2006, on longer differences for soft onsets), carried a
//! step further. The price is that the frames 30 ms apart overlap less (35% of a 46 ms window instead of 78%), so
//! noise alone makes more flux; the picker's noise floor (a local median) answers that.

use super::filterbank::Filterbank;

/// The SuperFlux difference distance mu in frames: the distance from the window's centre to where it first exceeds
/// `ratio` of its peak, in hops, at least 1 (paper eq. 3; the reference implementation's rule).
pub fn diff_frames(window: &[f32], hop_samples: f64, ratio: f64) -> usize {
    let peak = window.iter().cloned().fold(0.0f32, f32::max);
    let first = window
        .iter()
        .position(|w| (*w as f64) > ratio * peak as f64)
        .unwrap_or(0);
    let samples = window.len() as f64 / 2.0 - first as f64;
    ((samples / hop_samples).round() as usize).max(1)
}

/// Streaming SuperFlux: one magnitude frame in, one value of each envelope out (the flux `lag` frames back and
/// the slow flux `slow_lag` frames back).
pub struct SuperFlux {
    filterbank: Filterbank,
    log_mul: f32,
    max_bins: usize,
    lag: usize,
    slow_lag: usize,
    log: Vec<f32>,
    /// The band-maximum-filtered log spectra of the last max(`lag`, `slow_lag`) frames, a ring indexed by frame
    /// number.
    history: Vec<Vec<f32>>,
    frames: usize,
    envelope: Vec<f32>,
    slow: Vec<f32>,
}

/// The two onset envelopes of [`SuperFlux`], one value per frame each.
pub struct Envelopes {
    /// SuperFlux, differenced `lag` frames back (what the beats and tempo follow).
    pub flux: Vec<f32>,
    /// The slow flux, differenced `slow_lag` frames back (what the onsets are picked on).
    pub slow: Vec<f32>,
}

impl SuperFlux {
    /// A detector over `filterbank`, differencing `lag` (and, for the slow flux, `slow_lag`) frames back with a
    /// `max_bins`-band maximum filter.
    pub fn new(filterbank: Filterbank, log_mul: f32, max_bins: usize, lag: usize, slow_lag: usize) -> Self {
        let bands = filterbank.len();
        let (lag, slow_lag) = (lag.max(1), slow_lag.max(1));
        Self {
            filterbank,
            log_mul,
            max_bins: max_bins.max(1),
            lag,
            slow_lag,
            log: vec![0.0; bands],
            history: vec![vec![0.0; bands]; lag.max(slow_lag)],
            frames: 0,
            envelope: Vec::new(),
            slow: Vec::new(),
        }
    }

    /// The difference distance in frames.
    pub fn lag(&self) -> usize {
        self.lag
    }

    /// The slow flux's difference distance in frames.
    pub fn slow_lag(&self) -> usize {
        self.slow_lag
    }

    /// Adds one magnitude frame.
    pub fn push(&mut self, magnitudes: &[f32]) {
        self.filterbank.apply(magnitudes, &mut self.log);
        for v in self.log.iter_mut() {
            *v = log10(self.log_mul * *v + 1.0);
        }
        let ring = self.history.len();
        // The frame `lag` back is in slot (frames - lag) mod ring; this frame then takes the oldest slot.
        let back = |lag: usize| (self.frames + ring - lag) % ring;
        // The first `lag` frames have no frame to compare with: their flux is 0, as in the reference.
        let flux = if self.frames >= self.lag {
            positive_difference_sum(&self.log, &self.history[back(self.lag)])
        } else {
            0.0
        };
        let slow = if self.frames >= self.slow_lag {
            positive_difference_sum(&self.log, &self.history[back(self.slow_lag)])
        } else {
            0.0
        };
        self.envelope.push(flux);
        self.slow.push(slow);
        let slot = self.frames % ring;
        max_filter(&self.log, self.max_bins, &mut self.history[slot]);
        self.frames += 1;
    }

    /// The onset envelopes, one value per frame each.
    pub fn finish(self) -> Envelopes {
        Envelopes {
            flux: self.envelope,
            slow: self.slow,
        }
    }
}

/// A running maximum over `size` neighbouring values, centred like scipy's `maximum_filter` (edges use the values
/// that exist, which for odd sizes equals scipy's default reflection). Shifted passes, so each one vectorizes.
fn max_filter(values: &[f32], size: usize, out: &mut [f32]) {
    let before = size / 2;
    let after = size - 1 - before;
    let n = values.len().min(out.len());
    let (values, out) = (&values[..n], &mut out[..n]);
    out.copy_from_slice(values);
    let max = |a: f32, b: f32| if b > a { b } else { a };
    for shift in 1..=before.min(n) {
        for (o, v) in out[shift..].iter_mut().zip(values) {
            *o = max(*o, *v);
        }
    }
    for shift in 1..=after.min(n) {
        for (o, v) in out.iter_mut().zip(&values[shift..]) {
            *o = max(*o, *v);
        }
    }
}

/// Sum of max(0, a - b), in eight interleaved partial sums (a fixed order, so the result is deterministic, and one
/// the compiler vectorizes).
fn positive_difference_sum(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (a8.remainder(), b8.remainder());
    for (x, y) in a8.zip(b8) {
        for i in 0..8 {
            lanes[i] += (x[i] - y[i]).max(0.0);
        }
    }
    let tail: f32 = ra.iter().zip(rb).map(|(x, y)| (x - y).max(0.0)).sum();
    lanes.iter().sum::<f32>() + tail
}

/// log10(x) for x >= 1 (here x = mul * S + 1), to f32 precision without a libm call, so it vectorizes:
/// x = m 2^e with m in [1/sqrt 2, sqrt 2), and ln m = 2 atanh((m - 1) / (m + 1)) by its series to the 7th power
/// (Abramowitz & Stegun 4.1.27), whose first omitted term is below 3e-8 there.
#[inline]
pub fn log10(x: f32) -> f32 {
    const LN_2: f32 = std::f32::consts::LN_2;
    const LOG10_E: f32 = std::f32::consts::LOG10_E;
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if m > std::f32::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let ln_m = 2.0 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0))));
    (e as f32 * LN_2 + ln_m) * LOG10_E
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_is_two_frames_at_200_fps() {
        let stft = super::super::stft::Stft::new(44_100, 200.0, 2048.0 / 44_100.0, 1.0);
        assert_eq!(diff_frames(stft.window(), 220.5, 0.5), 2);
    }

    #[test]
    fn fast_log10_is_accurate() {
        for i in 0..100_000 {
            let x = 1.0 + i as f32 * 0.37;
            let (fast, exact) = (log10(x), (x as f64).log10());
            assert!(
                (fast as f64 - exact).abs() < 2e-6 * exact.max(1.0),
                "{x}: {fast} vs {exact}"
            );
        }
        assert_eq!(log10(1.0), 0.0);
    }

    #[test]
    fn maximum_filter_matches_scipy() {
        let mut out = [0.0; 5];
        max_filter(&[1.0, 3.0, 2.0, 0.0, 5.0], 3, &mut out);
        assert_eq!(out, [3.0, 3.0, 3.0, 5.0, 5.0]);
    }

    #[test]
    fn a_steady_spectrum_has_no_flux_and_a_new_note_has() {
        let fb = Filterbank::new(1024, 2048, 44_100, 24.0, 30.0, 17_000.0);
        let mut sf = SuperFlux::new(fb, 1.0, 3, 2, 6);
        let quiet = vec![1.0f32; 1024];
        let mut loud = quiet.clone();
        loud[100] = 500.0;
        for _ in 0..7 {
            sf.push(&quiet);
        }
        sf.push(&loud);
        let Envelopes { flux: env, slow } = sf.finish();
        assert!(env[..7].iter().all(|v| *v == 0.0), "{env:?}");
        assert!(env[7] > 1.0, "{env:?}");
        // A step: the same flux 2 and 6 frames back.
        assert!(slow[..7].iter().all(|v| *v == 0.0) && slow[7] == env[7], "{slow:?}");
    }

    #[test]
    fn the_slow_flux_sees_the_whole_of_a_soft_attack() {
        // A partial rising linearly over 100 ms (20 frames): the flux 6 frames back is several times that 2 back.
        let fb = Filterbank::new(1024, 2048, 44_100, 24.0, 30.0, 17_000.0);
        let mut sf = SuperFlux::new(fb, 1.0, 3, 2, 6);
        for k in 0..40 {
            let mut m = vec![0.0f32; 1024];
            m[100] = 50.0 * (k as f32 / 20.0).min(1.0);
            sf.push(&m);
        }
        let e = sf.finish();
        assert!(e.slow[10] > 2.5 * e.flux[10], "{} vs {}", e.slow[10], e.flux[10]);
        assert_eq!(e.flux[39], 0.0);
        assert_eq!(e.slow[39], 0.0);
    }
}
