//! The logarithmic triangular filterbank of SuperFlux (Böck & Widmer 2013; the reference implementation's
//! `Filter`): band edges `bands_per_octave` to the octave, aligned to A4 = 440 Hz, from `fmin` to `fmax`, mapped to
//! the nearest FFT bin; bands that land on the same bins are merged, so the low octaves, where bins are wider than
//! the bands, get one filter a bin. Filters have height 1 (not unit area), as in the reference.

/// One triangular filter over a run of bins.
#[derive(Debug, Clone, PartialEq)]
struct Filter {
    start: usize,
    weights: Vec<f32>,
}

/// A filterbank for one frame length and sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Filterbank {
    filters: Vec<Filter>,
}

impl Filterbank {
    /// The filterbank for `bins` magnitude bins of a `frame_len`-sample FFT at `rate` Hz.
    pub fn new(bins: usize, frame_len: usize, rate: u32, bands_per_octave: f64, fmin: f64, fmax: f64) -> Self {
        let fmax = fmax.min(rate as f64 / 2.0);
        let factor = 2f64.powf(1.0 / bands_per_octave);
        // Up from A4 until one frequency past fmax (the last filter's right corner), then down until one past fmin.
        let mut freqs = vec![440.0];
        let mut f = 440.0;
        while f <= fmax {
            f *= factor;
            freqs.push(f);
        }
        f = 440.0;
        while f >= fmin {
            f /= factor;
            freqs.push(f);
        }
        let bin_hz = rate as f64 / frame_len as f64;
        let mut edges: Vec<usize> = freqs
            .iter()
            .map(|f| (f / bin_hz).round())
            .filter(|b| *b < bins as f64)
            .map(|b| b as usize)
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let filters = edges
            .windows(3)
            .map(|w| {
                let (start, mid, stop) = (w[0], w[1], w[2]);
                let rising = (0..mid - start).map(|i| i as f32 / (mid - start) as f32);
                let falling = (0..stop - mid).map(|i| 1.0 - i as f32 / (stop - mid) as f32);
                Filter {
                    start,
                    weights: rising.chain(falling).collect(),
                }
            })
            .collect();
        Self { filters }
    }

    /// Number of bands.
    pub fn len(&self) -> usize {
        self.filters.len()
    }

    /// Whether there are no bands (a degenerate frequency range).
    pub fn is_empty(&self) -> bool {
        self.filters.is_empty()
    }

    /// Applies the filters to one magnitude frame, writing one value per band into `out`.
    pub fn apply(&self, magnitudes: &[f32], out: &mut [f32]) {
        for (o, f) in out.iter_mut().zip(&self.filters) {
            *o = dot(&magnitudes[f.start..f.start + f.weights.len()], &f.weights);
        }
    }
}

/// A dot product in eight interleaved partial sums (a fixed order, so deterministic, and vectorizable).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    if a.len() < 16 {
        return a.iter().zip(b).map(|(x, y)| x * y).sum();
    }
    let mut lanes = [0.0f32; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = a8.remainder().iter().zip(b8.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in a8.zip(b8) {
        for i in 0..8 {
            lanes[i] += x[i] * y[i];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_30_hz_to_17_khz_without_duplicates() {
        let fb = Filterbank::new(1024, 2048, 44_100, 24.0, 30.0, 17_000.0);
        // Reference implementation at these settings: 141 bands (low bands merged where bins are coarse).
        assert!((130..=150).contains(&fb.len()), "{}", fb.len());
        let first = &fb.filters[0];
        let last = &fb.filters[fb.len() - 1];
        assert!(first.start <= 2, "{}", first.start);
        assert!(((last.start + last.weights.len()) as f64 * 44_100.0 / 2048.0) < 17_800.0);
        for w in fb.filters.windows(2) {
            assert!(w[1].start > w[0].start);
        }
    }

    #[test]
    fn low_rates_stop_at_nyquist() {
        let fb = Filterbank::new(187, 375, 8_000, 24.0, 30.0, 17_000.0);
        assert!(!fb.is_empty());
        let last = &fb.filters[fb.len() - 1];
        assert!(last.start + last.weights.len() <= 187);
    }
}
