//! Inspection charts drawn with tiny-skia: the paper's Figure 5 panels ([`figure5()`]), the music sync chart
//! ([`sync_chart`]), the music analysis chart ([`analysis`]) and contact sheets of leaves ([`sheets`]). Each composes
//! the chart kit ([`kit`]): titles, axes with labelled ticks in data units, legends, text in an embedded font.

pub mod analysis;
pub mod figure5;
pub mod kit;
pub mod sheets;
pub mod sync;

use std::path::Path;

use tiny_skia::Pixmap;

pub use figure5::figure5;
pub use kit::{Line, Panel};
pub use sheets::{clip_sheet, leaf_panel, leaf_sheet, posture_grid, posture_sheet};
pub use sync::sync_chart;

/// Writes a pixmap as PNG, atomically.
pub fn save_png(pm: &Pixmap, path: &Path) -> std::io::Result<()> {
    let bytes = pm.encode_png().map_err(|e| std::io::Error::other(e.to_string()))?;
    crate::files::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    //! Every figure carries text where a reader looks for it: a title band, axis labels, captions.
    use super::kit::testing::ink;
    use super::*;
    use crate::posture::{FitModel, KeyChoice, PostureFit, Retarget};
    use crate::synth::{Edits, SynthOptions, TrendTrack, UnitLibrary};
    use crate::trajectory::{TrendOperator, curve};

    /// Asserts ink in each named box (x0, x1, y0, y1).
    fn assert_ink(pm: &Pixmap, figure: &str, boxes: &[(&str, u32, u32, u32, u32)]) {
        for &(what, x0, x1, y0, y1) in boxes {
            let n = ink(pm, x0, x1, y0, y1);
            assert!(
                n > 30,
                "{figure}: only {n} ink pixels in the {what} ({x0}..{x1} x {y0}..{y1})"
            );
        }
    }

    fn library() -> UnitLibrary {
        let clip = crate::example::builtin("flutter_sketch").expect("built-in clip");
        UnitLibrary::new(clip, TrendOperator::default()).expect("library")
    }

    #[test]
    fn figure5_has_a_title_panel_titles_legends_and_axis_labels() {
        let lib = library();
        let drawn = curve::builtin("s_curve").expect("trend").to_path().expect("path");
        let plan = lib
            .plan(
                &TrendTrack::new(&drawn, &lib),
                &SynthOptions::default(),
                &Edits::default(),
            )
            .expect("plan");
        let pm = figure5(&lib, &plan, &drawn);
        assert_eq!((pm.width(), pm.height()), (1680, 900));
        assert_ink(&pm, "figure5", &[("title", 0, 800, 0, 34)]);
        for i in 0..4 {
            let x0 = 420 * i;
            assert_ink(
                &pm,
                "figure5",
                &[
                    ("panel title", x0, x0 + 420, 34, 58),
                    ("legend", x0, x0 + 420, 58, 98),
                    ("x label", x0 + 64, x0 + 420, 880, 900),
                    ("x tick values", x0 + 64, x0 + 420, 860, 876),
                    ("y label", x0, x0 + 22, 300, 700),
                ],
            );
        }
    }

    #[test]
    fn sync_and_analysis_charts_have_titles_legends_and_labelled_axes() {
        let song = crate::audio::testsong::song(22_050, 8.0, 120.0, 120.0);
        let analysis = crate::audio::analyze_samples(&song.mono(), song.rate, &Default::default()).expect("analysis");
        let pm = analysis::render(&analysis);
        assert_eq!((pm.width(), pm.height()), (1600, 900));
        assert_ink(
            &pm,
            "analysis",
            &[
                ("title", 0, 800, 0, 34),
                ("legend", 64, 1600, 34, 54),
                ("time label", 700, 900, 880, 900),
                ("time values", 64, 1600, 858, 874),
                ("tempo label", 0, 24, 700, 850),
                ("waveform label", 0, 24, 80, 260),
            ],
        );

        let lib = library();
        let drawn = curve::builtin("straight").expect("trend").to_path().expect("path");
        let sync = crate::sync::MusicSync::new(crate::sync::Rhythm::from_analysis(&analysis), Default::default());
        let plan = sync
            .plan(
                &lib,
                &TrendTrack::new(&drawn, &lib),
                &SynthOptions::default(),
                &Edits::default(),
                0.5,
            )
            .expect("plan");
        let accents = crate::sync::detect::output_accents(&lib, &plan, 30.0);
        let pm = sync_chart(&lib, &plan, &sync.rhythm, 0.5, &accents, 1.0 / 30.0);
        assert_eq!((pm.width(), pm.height()), (1400, 420));
        assert_ink(
            &pm,
            "sync",
            &[
                ("title", 0, 700, 0, 34),
                ("legend", 64, 1400, 34, 54),
                ("beat strip label", 0, 64, 60, 100),
                ("time label", 600, 800, 400, 420),
                ("time values", 64, 1400, 378, 394),
                ("lateral label", 0, 22, 150, 374),
            ],
        );
    }

    #[test]
    fn sheets_have_titles_and_captions() {
        let leaves: Vec<_> = crate::leaf::BUILTIN_NAMES
            .iter()
            .filter_map(|n| crate::leaf::builtin(n))
            .collect();
        let pm = leaf_sheet(&leaves);
        assert_ink(&pm, "leaf sheet", &[("title", 0, 600, 0, 34)]);
        let h = pm.height();
        for i in 0..leaves.len() as u32 {
            assert_ink(&pm, "leaf sheet", &[("caption", 300 * i, 300 * i + 300, h - 26, h)]);
        }

        let clip = crate::example::builtin("spiral_sketch").expect("clip");
        let fit = PostureFit::fit(&clip, &KeyChoice::default(), FitModel::Shared).expect("fit");
        let maple = crate::leaf::builtin("maple").expect("leaf");
        let retarget = Retarget::from_drawing(&maple.points, &maple.parts, &clip.rest, &clip.parts, &fit);
        let pm = posture_sheet(&clip, &fit, &maple, &retarget, 6);
        let (w, h) = (pm.width(), pm.height());
        assert_ink(
            &pm,
            "posture sheet",
            &[
                ("title", 0, w / 2, 0, 34),
                ("example row label", 0, 110, 34, 144),
                ("leaf row label", 0, 110, 144, 254),
                ("frame captions", 110, w, h - 46, h - 24),
            ],
        );

        let pm = clip_sheet(&clip, 5);
        let (w, h) = (pm.width(), pm.height());
        assert_ink(
            &pm,
            "clip sheet",
            &[
                ("title", 0, w, 0, 34),
                ("subtitle and legend", 0, w, 34, 54),
                ("x label", 64, w, h - 20, h),
                ("y label", 0, 22, 100, h - 100),
            ],
        );
    }
}
