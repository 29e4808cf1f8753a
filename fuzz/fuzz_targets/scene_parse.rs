//! Scene parse + validate on arbitrary text: never a panic; a parse error always has a line and column, and a
//! scene that parses serializes back to text that parses to the same scene and the same problems.

#![no_main]

use std::path::Path;

use leafsong::scene::Scene;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.ron");
    // Files a scene names are looked up beside it; a folder that does not exist keeps the run hermetic.
    let base = Path::new("/nonexistent/leafsong-fuzz");
    match Scene::parse(text, path) {
        Err(e) => {
            let (line, col) = e.position.expect("a parse error has a position");
            assert!(line >= 1 && col >= 1, "{e}");
        }
        Ok(scene) => {
            let problems = scene.problems(base);
            // Round trip: what we write, we read back as the same scene (NaN fields compare unequal, skip them).
            let again = leafsong::files::to_ron(&scene);
            let back = Scene::parse(&again, path).unwrap_or_else(|e| panic!("re-parse failed: {e}\n{again}"));
            if scene == scene.clone() {
                assert_eq!(back, scene);
                assert_eq!(back.problems(base), problems);
            }
        }
    }
});
