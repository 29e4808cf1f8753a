//! The tempo curve: a tempogram followed by a Viterbi path over beat periods.
//!
//! Every `hop_s` seconds the onset envelope is cut to a `window_s` Hann window, its mean removed, and
//! autocorrelated (via the FFT): the tempogram of Grosche & Müller (IEEE TASLP 2011). Each period l frames gets
//! Ellis's duple tempo salience (Ellis, "Beat tracking by dynamic programming", JNMR 2007, eq. 7, "TPS2"),
//!
//! ```text
//! S(l) = W(l) * max(0, A(l) + 0.5 A(2l) + 0.25 A(2l - 1) + 0.25 A(2l + 1)),
//! W(l) = exp(-0.5 (log2(l / l0) / sigma)^2)          (the log-normal prior, l0 at prior_bpm)
//! ```
//!
//! so a period whose double is also strong (a duple metre) wins over its half. A Viterbi path through the periods,
//! with a Gaussian cost on each step's change of log2 period, picks one period per step: the tempo follows drift and
//! ramps, and an abrupt change is taken once the evidence for it outweighs the jump. The chosen period is refined by
//! a parabola through its salience and its neighbours'.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::params::TempoParams;
use super::stft::fast_len;

/// Salience added before the logarithm, so an empty window (silence) costs the same for every period.
const FLOOR: f64 = 1e-3;

/// The beat period along the song.
#[derive(Debug, Clone, PartialEq)]
pub struct TempoCurve {
    /// Envelope frame at the centre of each step.
    pub frames: Vec<usize>,
    /// Beat period at each step, in envelope frames (fractional).
    pub periods: Vec<f64>,
}

impl TempoCurve {
    /// The period at any frame: linear between steps, constant beyond the first and last.
    pub fn period_at(&self, frame: usize) -> f64 {
        let k = self.frames.partition_point(|f| *f <= frame);
        match (k, self.frames.len()) {
            (_, 0) => 0.0,
            (0, _) => self.periods[0],
            (k, n) if k >= n => self.periods[n - 1],
            (k, _) => {
                let (f0, f1) = (self.frames[k - 1] as f64, self.frames[k] as f64);
                let a = (frame as f64 - f0) / (f1 - f0);
                self.periods[k - 1] * (1.0 - a) + self.periods[k] * a
            }
        }
    }
}

/// Windowed autocorrelation of one envelope excerpt through the FFT (Wiener-Khinchin: the inverse transform of
/// the power spectrum).
struct Autocorrelation {
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    buf: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Autocorrelation {
    fn new(window: usize, max_lag: usize) -> Self {
        // Zero padding to window + max_lag makes the circular correlation linear for every lag we read.
        let len = fast_len(window + max_lag + 1);
        let mut planner = FftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(len);
        let inverse = planner.plan_fft_inverse(len);
        let scratch_len = forward.get_inplace_scratch_len().max(inverse.get_inplace_scratch_len());
        Self {
            buf: vec![Complex::default(); len],
            scratch: vec![Complex::default(); scratch_len],
            forward,
            inverse,
        }
    }

    /// The autocorrelation of `x` (zero-padded), normalised to 1 at lag 0, into `out` (lags 0..out.len()).
    /// All zeros when `x` has no energy.
    fn run(&mut self, x: &[f64], out: &mut [f64]) {
        self.buf.fill(Complex::default());
        for (b, v) in self.buf.iter_mut().zip(x) {
            b.re = *v;
        }
        self.forward.process_with_scratch(&mut self.buf, &mut self.scratch);
        for c in self.buf.iter_mut() {
            *c = Complex::new(c.norm_sqr(), 0.0);
        }
        self.inverse.process_with_scratch(&mut self.buf, &mut self.scratch);
        let zero = self.buf[0].re;
        let energy: f64 = x.iter().map(|v| v * v).sum();
        if energy <= 1e-24 || zero <= 0.0 {
            out.fill(0.0);
            return;
        }
        for (o, v) in out.iter_mut().zip(&self.buf) {
            *o = v.re / zero;
        }
    }
}

/// The envelope the tempogram reads: SuperFlux's `envelope` plus the bass band's flux `bass` (30-250 Hz, the
/// same frames) times `weight`, each scaled to its mean over the song so the weight is a share, whatever the
/// levels.
///
/// SuperFlux sums 141 quarter-tone bands of which about a dozen lie below 250 Hz, so hi-hats and a melody on every
/// eighth weigh as much as the kick and bass on every beat. At slow tempos their pulse then wins the tempogram:
/// generated 4/4 songs at 70-78 BPM (kick and bass on every beat, hi-hats and melody on eighths) were tracked at
/// twice their tempo, where madmom's tracker keeps it. By convention the beat is where the kick and the bass fall
/// (Goto, JNMR 30(2), 2001, chooses beat hypotheses by the drum pattern; Klapuri, Eronen & Astola, IEEE TASLP
/// 14(1), 2006, weigh accents register by register rather than summed over the spectrum), as the beats' phase
/// already follows the bass ([`super::phase`]). Weight 1 gives the bass register the whole spectrum's say. The
/// scaling is by means, not by how much bass there is: in music without a bass pulse (pads, strings) whatever the
/// band holds, down to its noise, gets that same say (two orchestral recordings moved, `docs/audio.md`); only a
/// song with no bass energy at all keeps SuperFlux's envelope.
pub fn register_weighted(envelope: &[f32], bass: &[f32], weight: f64) -> Vec<f32> {
    let mean = |v: &[f32]| v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64;
    let (me, mb) = (mean(envelope), mean(bass));
    if weight <= 0.0 || mb <= 0.0 || me <= 0.0 {
        return envelope.to_vec();
    }
    let scale = (weight * me / mb) as f32;
    envelope
        .iter()
        .enumerate()
        .map(|(i, &e)| e + scale * bass.get(i).copied().unwrap_or(0.0))
        .collect()
}

/// The tempo curve of an onset envelope at `fps` frames per second. Empty for an empty envelope.
pub fn tempo_curve(envelope: &[f32], fps: f64, p: &TempoParams) -> TempoCurve {
    let n = envelope.len();
    let hop = ((p.hop_s * fps).round() as usize).max(1);
    let win = ((p.window_s * fps).round() as usize).max(4);
    let lmin = ((60.0 * fps / p.max_bpm).round() as usize).max(1);
    let lmax = ((60.0 * fps / p.min_bpm).round() as usize).max(lmin + 2);
    let states = lmax - lmin + 1;
    if n == 0 {
        return TempoCurve {
            frames: vec![],
            periods: vec![],
        };
    }
    let steps: Vec<usize> = (0..n).step_by(hop).collect();

    let hann: Vec<f64> = (0..win)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (win - 1) as f64).cos())
        .collect();
    let l0 = 60.0 * fps / p.prior_bpm;
    let prior: Vec<f64> = (lmin..=lmax)
        .map(|l| (-0.5 * ((l as f64 / l0).log2() / p.prior_octaves).powi(2)).exp())
        .collect();
    let mut acf = Autocorrelation::new(win, 2 * lmax + 1);
    let mut acf_out = vec![0.0; 2 * lmax + 2];
    let mut segment = vec![0.0; win];
    let mut salience = vec![vec![0.0; states]; steps.len()];
    for (s, &centre) in steps.iter().enumerate() {
        let start = centre as i64 - (win / 2) as i64;
        for (i, x) in segment.iter_mut().enumerate() {
            let at = start + i as i64;
            *x = if at >= 0 && (at as usize) < n {
                envelope[at as usize] as f64
            } else {
                0.0
            };
        }
        let mean = segment.iter().sum::<f64>() / win as f64;
        for (x, w) in segment.iter_mut().zip(&hann) {
            *x = (*x - mean) * w;
        }
        acf.run(&segment, &mut acf_out);
        let a = &acf_out;
        for (k, l) in (lmin..=lmax).enumerate() {
            let tps2 = a[l] + 0.5 * a[2 * l] + 0.25 * a[2 * l - 1] + 0.25 * a[2 * l + 1];
            salience[s][k] = prior[k] * tps2.max(0.0);
        }
    }

    // Viterbi over periods (log-probabilities: log salience, Gaussian step cost in log2 period).
    let log_l: Vec<f64> = (lmin..=lmax).map(|l| (l as f64).log2()).collect();
    let inv_var = 1.0 / (2.0 * p.change_octaves * p.change_octaves);
    let transition: Vec<f64> = (0..states)
        .flat_map(|to| (0..states).map(move |from| (to, from)))
        .map(|(to, from)| -(log_l[to] - log_l[from]).powi(2) * inv_var)
        .collect();
    let mut score: Vec<f64> = salience[0].iter().map(|s| (s + FLOOR).ln()).collect();
    let mut back = vec![vec![0u16; states]; steps.len()];
    let mut next = vec![0.0; states];
    for s in 1..steps.len() {
        for to in 0..states {
            let row = &transition[to * states..(to + 1) * states];
            let (mut best, mut arg) = (f64::NEG_INFINITY, 0);
            for (from, (sc, t)) in score.iter().zip(row).enumerate() {
                let v = sc + t;
                if v > best {
                    best = v;
                    arg = from;
                }
            }
            next[to] = best + (salience[s][to] + FLOOR).ln();
            back[s][to] = arg as u16;
        }
        std::mem::swap(&mut score, &mut next);
    }
    let mut state = argmax(&score);
    let mut path = vec![0usize; steps.len()];
    for s in (0..steps.len()).rev() {
        path[s] = state;
        state = back[s][state] as usize;
    }
    let periods = path
        .iter()
        .zip(&salience)
        .map(|(&k, sal)| (lmin + k) as f64 + parabolic_offset(sal, k))
        .collect();
    TempoCurve { frames: steps, periods }
}

fn argmax(v: &[f64]) -> usize {
    let mut arg = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[arg] {
            arg = i;
        }
    }
    arg
}

/// The offset in (-0.5, 0.5) of the vertex of the parabola through v[k-1], v[k], v[k+1], where v[k] is a local
/// maximum; 0 elsewhere.
fn parabolic_offset(v: &[f64], k: usize) -> f64 {
    if k == 0 || k + 1 >= v.len() {
        return 0.0;
    }
    let (a, b, c) = (v[k - 1], v[k], v[k + 1]);
    let denom = a - 2.0 * b + c;
    if b < a || b < c || denom >= 0.0 {
        return 0.0;
    }
    (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bass_register_adds_its_mean_scaled_share() {
        let env = [1.0f32, 3.0, 1.0, 3.0];
        let bass = [4.0f32, 0.0, 4.0, 0.0];
        // Both means are 2, so at weight 1 the bass adds as it is, at 0.5 half of it.
        assert_eq!(register_weighted(&env, &bass, 1.0), vec![5.0, 3.0, 5.0, 3.0]);
        assert_eq!(register_weighted(&env, &bass, 0.5), vec![3.0, 3.0, 3.0, 3.0]);
        // Louder bass, same share: the scale follows the means.
        let loud: Vec<f32> = bass.iter().map(|b| 10.0 * b).collect();
        assert_eq!(register_weighted(&env, &loud, 1.0), vec![5.0, 3.0, 5.0, 3.0]);
        // No weight, no bass energy, or no envelope: the envelope as it is.
        assert_eq!(register_weighted(&env, &bass, 0.0), env.to_vec());
        assert_eq!(register_weighted(&env, &[0.0; 4], 1.0), env.to_vec());
        assert_eq!(register_weighted(&[0.0; 4], &bass, 1.0), vec![0.0; 4]);
        // A shorter bass track (it never is, but the envelope sets the length).
        assert_eq!(register_weighted(&env, &bass[..2], 1.0).len(), 4);
    }

    fn clicks(period_s: impl Fn(f64) -> f64, seconds: f64, fps: f64) -> Vec<f32> {
        let mut env = vec![0.0f32; (seconds * fps) as usize];
        let mut t = 0.5;
        while t < seconds {
            env[(t * fps) as usize] = 5.0;
            t += period_s(t);
        }
        env
    }

    #[test]
    fn steady_clicks_give_their_tempo() {
        let env = clicks(|_| 0.5, 30.0, 200.0);
        let curve = tempo_curve(&env, 200.0, &TempoParams::default());
        for p in &curve.periods {
            assert!((60.0 * 200.0 / p - 120.0).abs() < 1.5, "{p}");
        }
    }

    #[test]
    fn a_ramp_is_followed() {
        // 90 -> 130 BPM over 40 s.
        let bpm = |t: f64| 90.0 + 40.0 * t / 40.0;
        let env = clicks(|t| 60.0 / bpm(t), 40.0, 200.0);
        let curve = tempo_curve(&env, 200.0, &TempoParams::default());
        for (f, p) in curve.frames.iter().zip(&curve.periods) {
            let t = *f as f64 / 200.0;
            if (6.0..34.0).contains(&t) {
                let got = 60.0 * 200.0 / p;
                assert!((got - bpm(t)).abs() < 0.04 * bpm(t), "t {t}: {got} vs {}", bpm(t));
            }
        }
    }

    #[test]
    fn silence_and_empty_input_do_not_fail() {
        assert!(tempo_curve(&[], 200.0, &TempoParams::default()).frames.is_empty());
        let c = tempo_curve(&[0.0; 1000], 200.0, &TempoParams::default());
        assert_eq!(c.frames.len(), c.periods.len());
        assert!(c.periods.iter().all(|p| p.is_finite()));
    }
}
