//! The short-time Fourier transform, streamed: samples go in as they are decoded, magnitude frames come out.
//!
//! Frames follow madmom's offline framing: frame k is centred on sample floor(k * rate / fps), the signal is
//! zero outside [0, n), and there are ceil(n * fps / rate) frames. The frame keeps its duration at every sample
//! rate (2048 samples at 44.1 kHz), so the bins are about 21.5 Hz apart at any rate, and the window is scaled to
//! the sum of the 2048-sample Hann window, so a sinusoid has the same magnitude at every rate.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

/// Sum of the symmetric 2048-sample Hann window, (2048 - 1) / 2: the magnitude scale of every frame length.
const REFERENCE_WINDOW_SUM: f64 = 1023.5;

/// The smallest 5-smooth number (2^a 3^b 5^c) at least `n`: sizes rustfft transforms with its fast radices.
pub fn fast_len(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

/// A streaming STFT of one signal.
///
/// Frames are transformed two at a time: one complex FFT of a + i b gives both real spectra, A(k) = (Z(k) +
/// conj Z(N-k)) / 2 and B(k) = (Z(k) - conj Z(N-k)) / 2i (the standard two-for-one real FFT, e.g. Press et al.,
/// Numerical Recipes, 3rd ed., section 12.3), with no twiddle post-processing: a third faster than one real FFT a
/// frame.
pub struct Stft {
    rate: f64,
    fps: f64,
    len: usize,
    window: Vec<f32>,
    fft: Arc<dyn Fft<f32>>,
    /// The windowed frame waiting for a partner.
    first: Vec<f32>,
    has_first: bool,
    second: Vec<f32>,
    spectrum: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    magnitudes: [Vec<f32>; 2],
    /// Samples from absolute index `buf_start` on.
    buf: Vec<f32>,
    buf_start: u64,
    pushed: u64,
    next_frame: u64,
}

impl Stft {
    /// A transform of a signal at `rate` Hz, with frames of `frame_s` seconds every 1 / `fps` seconds, of the
    /// signal times `gain`.
    pub fn new(rate: u32, fps: f64, frame_s: f64, gain: f64) -> Self {
        let len = fast_len(((frame_s * rate as f64).round() as usize).max(16));
        // The symmetric Hann window (numpy.hanning, as madmom uses), scaled to the reference sum; the gain rides on
        // the window, so it costs nothing per sample.
        let denom = (len - 1) as f64;
        let scale = gain * REFERENCE_WINDOW_SUM / (denom / 2.0);
        let window = (0..len)
            .map(|n| ((0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / denom).cos()) * scale) as f32)
            .collect();
        let fft = FftPlanner::<f32>::new().plan_fft_forward(len);
        Self {
            rate: rate as f64,
            fps,
            len,
            window,
            first: vec![0.0; len],
            has_first: false,
            second: vec![0.0; len],
            spectrum: vec![Complex::default(); len],
            scratch: vec![Complex::default(); fft.get_inplace_scratch_len()],
            fft,
            magnitudes: [vec![0.0; len / 2], vec![0.0; len / 2]],
            buf: Vec::new(),
            buf_start: 0,
            pushed: 0,
            next_frame: 0,
        }
    }

    /// Frame length in samples.
    pub fn frame_len(&self) -> usize {
        self.len
    }

    /// The window (scaled), for the SuperFlux difference distance.
    pub fn window(&self) -> &[f32] {
        &self.window
    }

    /// Number of magnitude bins per frame (DC up to, not including, Nyquist, as madmom).
    pub fn bins(&self) -> usize {
        self.len / 2
    }

    /// Centre sample of frame k.
    fn centre(&self, k: u64) -> i64 {
        (k as f64 * self.rate / self.fps).floor() as i64
    }

    fn start(&self, k: u64) -> i64 {
        self.centre(k) - (self.len / 2) as i64
    }

    /// Adds samples; `on_frame` receives the magnitudes of every frame that is now complete, in order.
    pub fn push(&mut self, samples: &[f32], on_frame: &mut impl FnMut(&[f32])) {
        self.buf.extend_from_slice(samples);
        self.pushed += samples.len() as u64;
        while self.start(self.next_frame) + self.len as i64 <= self.pushed as i64 {
            self.frame(on_frame);
        }
        self.compact();
    }

    /// Ends the signal: emits the remaining frames (zero beyond the end) and returns the number of frames.
    pub fn finish(&mut self, on_frame: &mut impl FnMut(&[f32])) -> u64 {
        let total = (self.pushed as f64 * self.fps / self.rate).ceil() as u64;
        while self.next_frame < total {
            self.frame(on_frame);
        }
        if self.has_first {
            // The last frame's partner is silence.
            self.second.fill(0.0);
            self.transform(1, on_frame);
        }
        self.buf.clear();
        self.next_frame
    }

    /// Drops samples no later frame needs, when that frees a good share of the buffer.
    fn compact(&mut self) {
        let needed = self.start(self.next_frame).max(0) as u64;
        let drop = needed.saturating_sub(self.buf_start) as usize;
        if drop > 0 && drop >= self.buf.len() / 2 {
            self.buf.drain(..drop.min(self.buf.len()));
            self.buf_start += drop as u64;
        }
    }

    /// Windows the next frame; every second frame, transforms the pair.
    fn frame(&mut self, on_frame: &mut impl FnMut(&[f32])) {
        let start = self.start(self.next_frame);
        let (buf_start, available) = (self.buf_start as i64, self.pushed as i64);
        // The part of the frame inside the signal, as offsets into the frame.
        let lo = (buf_start.max(0) - start).clamp(0, self.len as i64) as usize;
        let hi = (available - start).clamp(lo as i64, self.len as i64) as usize;
        let target = if self.has_first {
            &mut self.second
        } else {
            &mut self.first
        };
        target[..lo].fill(0.0);
        target[hi..].fill(0.0);
        let from = (start + lo as i64 - buf_start) as usize;
        let samples = &self.buf[from..from + (hi - lo)];
        for ((x, s), w) in target[lo..hi].iter_mut().zip(samples).zip(&self.window[lo..hi]) {
            *x = s * w;
        }
        self.next_frame += 1;
        if self.has_first {
            self.transform(2, on_frame);
        } else {
            self.has_first = true;
        }
    }

    /// Transforms `first` and `second` together and emits the first `count` of their magnitude frames.
    fn transform(&mut self, count: usize, on_frame: &mut impl FnMut(&[f32])) {
        for ((z, a), b) in self.spectrum.iter_mut().zip(&self.first).zip(&self.second) {
            *z = Complex::new(*a, *b);
        }
        self.fft.process_with_scratch(&mut self.spectrum, &mut self.scratch);
        let n = self.len;
        let [ma, mb] = &mut self.magnitudes;
        let z = &self.spectrum;
        let split = |p: Complex<f32>, q: Complex<f32>| {
            // 2A = Z(k) + conj Z(N-k), 2iB = Z(k) - conj Z(N-k).
            let (are, aim) = (p.re + q.re, p.im - q.im);
            let (bre, bim) = (p.re - q.re, p.im + q.im);
            (
                0.5 * (are * are + aim * aim).sqrt(),
                0.5 * (bre * bre + bim * bim).sqrt(),
            )
        };
        (ma[0], mb[0]) = split(z[0], z[0]);
        // Z(N-k) for k = 1 .. N/2 - 1 runs backwards from the end.
        let mirrored = z[n - n / 2 + 1..].iter().rev();
        for (((p, q), a), b) in z[1..n / 2].iter().zip(mirrored).zip(&mut ma[1..]).zip(&mut mb[1..]) {
            (*a, *b) = split(*p, *q);
        }
        self.has_first = false;
        on_frame(&self.magnitudes[0]);
        if count == 2 {
            on_frame(&self.magnitudes[1]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_len_is_5_smooth_and_exact_at_44k() {
        assert_eq!(fast_len(2048), 2048);
        assert_eq!(fast_len(4458), 4500);
        assert_eq!(fast_len(7), 8);
    }

    #[test]
    fn framing_does_not_depend_on_block_size() {
        let signal: Vec<f32> = (0..10_000).map(|i| ((i as f32) * 0.01).sin()).collect();
        let run = |block: usize| {
            let mut stft = Stft::new(44_100, 200.0, 2048.0 / 44_100.0, 1.0);
            let mut frames = Vec::new();
            for b in signal.chunks(block) {
                stft.push(b, &mut |m| frames.push(m.to_vec()));
            }
            stft.finish(&mut |m| frames.push(m.to_vec()));
            frames
        };
        let a = run(10_000);
        assert_eq!(a.len(), (10_000.0f64 * 200.0 / 44_100.0).ceil() as usize);
        assert_eq!(a, run(333));
        assert_eq!(a, run(1));
    }

    #[test]
    fn sinusoid_magnitude_is_the_same_at_any_rate() {
        let peak = |rate: u32| {
            let signal: Vec<f32> = (0..rate as usize)
                .map(|i| (2.0 * std::f32::consts::PI * 1000.0 * i as f32 / rate as f32).sin())
                .collect();
            let mut stft = Stft::new(rate, 200.0, 2048.0 / 44_100.0, 1.0);
            let mut best = 0.0f32;
            stft.push(&signal, &mut |m| best = best.max(m.iter().cloned().fold(0.0, f32::max)));
            best
        };
        let (a, b) = (peak(44_100), peak(96_000));
        // Within the Hann window's scalloping loss (1.4 dB) of A * sum / 2.
        assert!(a > 511.75 * 0.83 && a < 511.75 * 1.01, "{a}");
        assert!((a - b).abs() / a < 0.17, "{a} {b}");
    }
}
