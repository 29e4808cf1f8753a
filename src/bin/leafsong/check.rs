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
        let leaves: usize = scene
            .groups
            .iter()
            .map(|g| match &g.spawn {
                leafsong::scene::Spawn::Times(t) => t.len(),
                _ => g.count,
            })
            .sum();
        println!(
            "{}: ok ({} groups, {} leaves before looping, {} s at {} fps)",
            path.display(),
            scene.groups.len(),
            leaves,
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
