//! Adaptive peak picking (Böck, Krebs & Schedl, "Evaluating the online capabilities of onset detection methods",
//! ISMIR 2012; SuperFlux's offline settings). Frame i is an onset when
//!
//! ```text
//! e(i) = max e[i - pre_max, i + post_max]   and   e(i) >= mean e[i - pre_avg, i + post_avg] + delta(i),
//! delta(i) = max(threshold, noise_floor * median e[i - w, i + w])
//! ```
//!
//! The median term is the adaptive threshold of Bello et al. ("A tutorial on onset detection in music signals",
//! IEEE TSAP 2005, section V-A), used as a floor under SuperFlux's fixed threshold: where noise keeps the envelope
//! high (its median is the noise's flux, the notes being sparse), a peak must clear that; elsewhere the fixed
//! threshold decides, as before.
//!
//! with the signal taken as 0 outside the envelope (scipy's `mode='constant'`, as madmom); a detection within
//! `combine` seconds of the previous detection is dropped.

use super::params::PeakParams;

/// Frames of the onsets in `envelope` (at `fps` frames per second).
pub fn pick(envelope: &[f32], fps: f64, p: &PeakParams) -> Vec<usize> {
    let frames = |s: f64| (s * fps).round() as usize;
    let (pre_max, post_max) = (frames(p.pre_max), frames(p.post_max));
    let (pre_avg, post_avg) = (frames(p.pre_avg), frames(p.post_avg));
    let n = envelope.len();
    // Moving sums in f64, so the running sum does not drift over a long song.
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0f64);
    for v in envelope {
        prefix.push(prefix[prefix.len() - 1] + *v as f64);
    }
    let avg_len = (pre_avg + post_avg + 1) as f64;
    let reach = frames(p.noise_window);
    let mut window: Vec<f32> = Vec::with_capacity(2 * reach + 1);
    let mut detections = Vec::new();
    for (i, &v) in envelope.iter().enumerate() {
        if v <= 0.0 {
            continue;
        }
        let lo = i.saturating_sub(pre_max);
        let hi = (i + post_max + 1).min(n);
        // Outside the envelope counts as 0, which never beats a positive value.
        if envelope[lo..hi].iter().any(|w| *w > v) {
            continue;
        }
        let (alo, ahi) = (i.saturating_sub(pre_avg), (i + post_avg + 1).min(n));
        let mean = (prefix[ahi] - prefix[alo]) / avg_len;
        if (v as f64) < mean + p.threshold as f64 {
            continue;
        }
        // The median only where a peak has cleared the fixed threshold: a few per second, not every frame.
        if p.noise_floor > 0.0 && reach > 0 {
            window.clear();
            window.extend_from_slice(&envelope[i.saturating_sub(reach)..(i + reach + 1).min(n)]);
            let m = window.len() / 2;
            let (_, median, _) = window.select_nth_unstable_by(m, f32::total_cmp);
            if (v as f64) < mean + (p.noise_floor * *median) as f64 {
                continue;
            }
        }
        detections.push(i);
    }
    // Keep the first detection, and each later one more than `combine` after the detection before it.
    let combine = p.combine * fps;
    let mut kept = Vec::with_capacity(detections.len());
    for (k, &d) in detections.iter().enumerate() {
        if k == 0 || (d - detections[k - 1]) as f64 > combine {
            kept.push(d);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_isolated_peaks_above_the_moving_average() {
        let mut env = vec![0.1f32; 200];
        env[50] = 3.0;
        env[120] = 1.0; // below mean + 1.1
        env[150] = 2.5;
        env[153] = 2.0; // not the maximum of its window
        let on = pick(&env, 200.0, &PeakParams::default());
        assert_eq!(on, vec![50, 150]);
    }

    #[test]
    fn a_noisy_passage_raises_the_threshold_to_its_floor() {
        // Noise whose flux hovers at 2 (median 2): a peak of 3.5 clears mean + 1.1 but not mean + the floor.
        let mut env: Vec<f32> = (0..400).map(|i| if i % 2 == 0 { 1.8 } else { 2.2 }).collect();
        env[200] = 3.5;
        env[300] = 5.0;
        assert_eq!(pick(&env, 200.0, &PeakParams::default()), vec![300]);
        let off = PeakParams {
            noise_floor: 0.0,
            ..PeakParams::default()
        };
        assert!(pick(&env, 200.0, &off).contains(&200));
    }

    #[test]
    fn plateaus_are_combined() {
        let mut env = vec![0.0f32; 100];
        env[40] = 2.0;
        env[41] = 2.0;
        assert_eq!(pick(&env, 200.0, &PeakParams::default()), vec![40]);
    }

    #[test]
    fn empty_and_silent_envelopes_have_no_onsets() {
        assert!(pick(&[], 200.0, &PeakParams::default()).is_empty());
        assert!(pick(&[0.0; 50], 200.0, &PeakParams::default()).is_empty());
    }
}
