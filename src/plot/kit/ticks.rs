//! Tick values: round numbers on a 1-2-5 step, and their labels at the step's precision.

/// The labelled values of one axis (the default has none).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ticks {
    /// The distance between neighbouring values: 1, 2 or 5 times a power of ten.
    pub step: f64,
    /// Every multiple of `step` in the range, increasing.
    pub values: Vec<f64>,
}

/// The smallest 1-2-5 step (1, 2 or 5 times a power of ten) that splits `span` into at most `count` steps.
pub fn nice_step(span: f64, count: usize) -> f64 {
    let raw = span.abs() / count.max(1) as f64;
    if !raw.is_finite() || raw <= 0.0 {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    // A tiny slack so a span of exactly count steps keeps that step despite rounding.
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

impl Ticks {
    /// The multiples of a 1-2-5 step in `lo..=hi`, about `count` of them at most (empty for a range that is not
    /// finite).
    pub fn nice(lo: f64, hi: f64, count: usize) -> Ticks {
        if !(lo.is_finite() && hi.is_finite()) {
            return Ticks::default();
        }
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let step = nice_step(hi - lo, count);
        let (first, last) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
        // Multiplying (not adding up steps) keeps 0.1 * 3 from drifting to 0.30000000000000004 in the labels.
        let values = (first..=last).map(|k| k as f64 * step + 0.0).collect();
        Ticks { step, values }
    }

    /// Digits after the decimal point that tell these values apart.
    pub fn decimals(&self) -> usize {
        // At most 12: a step of zero (no values) would otherwise ask for endless digits.
        (-(self.step.log10() + 1e-9).floor()).clamp(0.0, 12.0) as usize
    }

    /// The label of a value at the step's precision, the same digits on every tick ("0.5", "1.0", "120"; never "-0").
    pub fn label(&self, value: f64) -> String {
        let text = format!("{:.*}", self.decimals(), value);
        match text.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            _ => text,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &Ticks) -> Vec<String> {
        t.values.iter().map(|v| t.label(*v)).collect()
    }

    #[test]
    fn steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(10.0, 10), 1.0);
        assert_eq!(nice_step(180.0, 10), 20.0);
        assert_eq!(nice_step(0.84, 5), 0.2);
        assert_eq!(nice_step(3.0, 8), 0.5);
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert_eq!(nice_step(f64::NAN, 5), 1.0);
    }

    #[test]
    fn ticks_are_the_round_values_in_the_range() {
        assert_eq!(labels(&Ticks::nice(0.0, 10.0, 6)), ["0", "2", "4", "6", "8", "10"]);
        assert_eq!(labels(&Ticks::nice(0.13, 0.97, 5)), ["0.2", "0.4", "0.6", "0.8"]);
        assert_eq!(
            labels(&Ticks::nice(-3.7, 12.2, 8)),
            ["-2", "0", "2", "4", "6", "8", "10", "12"]
        );
        assert_eq!(labels(&Ticks::nice(40.0, 220.0, 10)).len(), 10);
        assert_eq!(
            labels(&Ticks::nice(0.0, 35.0, 8)),
            ["0", "5", "10", "15", "20", "25", "30", "35"]
        );
        assert_eq!(
            labels(&Ticks::nice(-0.25, 0.25, 5)),
            ["-0.2", "-0.1", "0.0", "0.1", "0.2"]
        );
        assert_eq!(labels(&Ticks::nice(1.0, 0.0, 2)), ["0.0", "0.5", "1.0"]);
    }

    #[test]
    fn a_range_that_is_not_finite_has_no_ticks() {
        assert!(Ticks::nice(0.0, f64::INFINITY, 5).values.is_empty());
        assert!(Ticks::nice(f64::NAN, 1.0, 5).values.is_empty());
    }
}
