//! `leafsong check SCENE`: validate a scene and name every problem.

use std::path::PathBuf;

use leafsong::scene::Scene;

use super::{Failure, fail};

/// Checks a scene: exit 0 when it is usable, 2 with every problem listed when not.
pub fn run(path: PathBuf) -> Result<(), Failure> {
    let scene = Scene::load(&path)?;
    let base = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let problems = scene.problems(&base);
    if problems.is_empty() {
        use leafsong::scene::Spawn;
        let by_music = |g: &&leafsong::scene::Group| matches!(g.spawn, Spawn::Beats { .. } | Spawn::Markers(_));
        let leaves: usize = scene
            .groups
            .iter()
            .filter(|g| !by_music(g))
            .map(|g| match &g.spawn {
                // (Times at or past the end are dropped by the build.)
                Spawn::Times(t) => t.iter().filter(|s| **s < scene.duration).count(),
                _ => g.count,
            })
            .sum();
        let music = scene.groups.iter().filter(by_music).count();
        println!(
            "{}: ok ({} groups, {} leaves before looping{}, {} s at {} fps)",
            path.display(),
            scene.groups.len(),
            leaves,
            if music > 0 {
                format!(", {music} groups spawned on the music's beats or markers")
            } else {
                String::new()
            },
            scene.duration,
            scene.fps
        );
        return Ok(());
    }
    let lines: Vec<String> = problems.iter().map(|p| format!("{}: {p}", path.display())).collect();
    Err(fail(
        2,
        format!(
            "{} problem{}:\n{}",
            problems.len(),
            if problems.len() == 1 { "" } else { "s" },
            lines.join("\n")
        ),
    ))
}
