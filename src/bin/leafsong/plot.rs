//! `leafsong plot`: the paper's Figure 5 panels for a synthesis, or the beat-grid chart with `--music`.

use std::path::Path;

use super::Failure;
use super::synth::{SynthArgs, Synthesis};

/// Runs `plot`: draws the synthesis of `input` to `output` and lists its steps, as `--pin` names them.
pub fn run(input: &SynthArgs, output: &Path) -> Result<(), Failure> {
    let s = Synthesis::run(input)?;
    s.plot(output)?;
    println!("wrote {}", output.display());
    // The steps as numbered in the plot: what `--pin STEP=UNIT[m]` and `--exclude UNIT` name.
    for (i, u) in s.plan.units(&s.lib).enumerate() {
        let m = if u.mirrored { "m" } else { "" };
        println!("step {i}: unit {}{m} (--pin {i}={}{m})", u.source, u.source);
    }
    Ok(())
}
