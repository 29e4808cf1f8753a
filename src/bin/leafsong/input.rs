//! What `render` and `export` read: the scene named on the command line or the embedded default, and a frame range.

use std::path::{Path, PathBuf};

use leafsong::audio::{self, AnalyzeOptions, sections};
use leafsong::render::video::Pending;
use leafsong::scene::Scene;
use leafsong::scene::music_video::{self, MusicVideo};

use super::{Failure, fail};

/// The default scene, embedded so the main job runs from any folder.
pub const DEFAULT_SCENE: &str = include_str!("../../../scenes/music_dance.ron");
/// Its name: the scene file's stem, and the output's.
pub const DEFAULT_NAME: &str = "music_dance";
/// The default scene's music (`assets/music/LICENSE`: CC0-1.0), embedded with it.
const DEFAULT_MUSIC: &[u8] = include_bytes!("../../../assets/music/falling_light.ogg");

/// A scene ready to render.
pub struct Loaded {
    pub scene: Scene,
    /// The folder its paths are relative to.
    pub base: PathBuf,
    /// For messages.
    pub name: String,
    /// For file names: the scene file's stem.
    pub stem: String,
    /// The music's file name, for messages.
    pub music_name: Option<String>,
    /// A scene made from a song: the RON it was read back from (what `--scene-out` saves once the render is
    /// checked).
    pub generated: Option<String>,
    /// The embedded music written to a temporary file (removed when this is dropped), for the default scene.
    _music: Option<Pending>,
}

fn file_name_of(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or_else(|| path.to_string(), |n| n.to_string_lossy().into_owned())
}

/// The scene named on the command line, or the embedded default (its music written to a temporary file, since
/// ffmpeg reads files).
pub fn load_scene(path: Option<&Path>) -> Result<Loaded, Failure> {
    Ok(match path {
        Some(path) => {
            let scene = Scene::load(path)?;
            let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "render".into());
            Loaded {
                generated: None,
                music_name: scene.music.as_ref().map(|m| file_name_of(&m.path)),
                scene,
                base,
                name: path.display().to_string(),
                stem,
                _music: None,
            }
        }
        None => {
            let mut scene = Scene::parse(DEFAULT_SCENE, Path::new(&format!("{DEFAULT_NAME}.ron")))?;
            let mut music = None;
            let music_name = scene.music.as_ref().map(|m| file_name_of(&m.path));
            if let Some(m) = scene.music.as_mut() {
                let tmp = Pending::new(&std::env::temp_dir().join("leafsong_falling_light.ogg"))
                    .map_err(|e| fail(1, e.to_string()))?;
                std::fs::write(tmp.path(), DEFAULT_MUSIC)
                    .map_err(|e| fail(1, format!("{}: cannot write: {e}", tmp.path().display())))?;
                m.path = tmp.path().to_string_lossy().into_owned();
                music = Some(tmp);
            }
            Loaded {
                generated: None,
                scene,
                base: PathBuf::from("."),
                name: format!("the default scene ({DEFAULT_NAME})"),
                stem: DEFAULT_NAME.into(),
                music_name,
                _music: music,
            }
        }
    })
}

/// The frames `A..B` (half-open, as Rust ranges) of a scene at `fps`, or all of them.
pub fn frame_range(frames: Option<&str>, scene: &Scene, fps: f64) -> Result<std::ops::Range<usize>, Failure> {
    let total = (scene.duration * fps).round() as usize;
    let Some(r) = frames else {
        return Ok(0..total);
    };
    let (s, e) = r
        .split_once("..")
        .ok_or_else(|| fail(2, format!("--frames: expected A..B, got `{r}`")))?;
    let p = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| fail(2, format!("--frames: `{x}` is not a whole number")))
    };
    let (s, e) = (p(s)?, p(e)?);
    if s >= e || e > total {
        return Err(fail(
            2,
            format!("--frames: {r} is empty or past the last frame ({total} frames)"),
        ));
    }
    Ok(s..e)
}

/// A music video's scene: made from the song's analysis (`scene` None, as `video` says), or the scene at `scene`
/// with its music replaced by the song. Written as RON and read back, so the frames rendered from it are those of
/// file [`Loaded::generated`] holds (what `--scene-out` saves); its music path is the song's absolute path, so the file works from
/// any folder.
pub fn load_music_video(scene: Option<&Path>, song: &Path, video: &MusicVideo) -> Result<Loaded, Failure> {
    let song_abs = std::fs::canonicalize(song).map_err(|e| fail(2, format!("{}: cannot read: {e}", song.display())))?;
    // Every analysis error is about the song (unreadable, not audio, damaged): exit code 2, as `analyze`.
    let (analysis, _) = audio::analyze_cached(&song_abs, &AnalyzeOptions::default())
        .map_err(|e| fail(2, format!("{}: {e}", song.display())))?;
    if !(analysis.duration.is_finite() && analysis.duration > 0.0) {
        return Err(fail(2, format!("{}: the song has no samples", song.display())));
    }
    let music_path = song_abs.to_string_lossy().into_owned();
    let (made, base, name) = match scene {
        None => {
            let found = sections::find(&analysis, &sections::SectionParams::default());
            let scene = music_video::scene(&music_path, &analysis, &found, video);
            let name = format!(
                "the {} music video of {}",
                video.style.name(),
                file_name_of(&music_path)
            );
            (scene, PathBuf::from("."), name)
        }
        Some(path) => {
            let scene = Scene::load(path)?;
            let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let name = format!("{} with {}", path.display(), file_name_of(&music_path));
            (
                music_video::with_music(scene, &music_path, analysis.duration),
                base,
                name,
            )
        }
    };
    let text = format!(
        "// Made by `leafsong render --music {}`; edit it and render it again with `leafsong render THIS_FILE`.\n{}\n",
        song.display(),
        leafsong::files::to_ron(&made)
    );
    let scene = Scene::parse(&text, Path::new("generated scene"))?;
    let stem = song
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "video".into());
    Ok(Loaded {
        generated: Some(text),
        music_name: Some(file_name_of(&music_path)),
        scene,
        base,
        name,
        stem,
        _music: None,
    })
}
