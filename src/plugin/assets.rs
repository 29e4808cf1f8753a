//! Asset loaders: scenes (RON), example clips (RON), leaf drawings (RON) and cached music analyses (the JSON the
//! analysis cache writes, `src/audio/cache.rs`). Every error names the file, and the line and column where the
//! parser knows them (`scenes/calm.ron:3:9: ...`).
//!
//! One path rule with the CLI: the files a scene names are relative to the scene file
//! (`scenes/calm.ron` naming `../assets/music/song.ogg` means `assets/music/song.ogg` of the asset folder). A scene
//! reaches only files inside the asset folder: a path that leaves it (or an absolute one) is the scene's load error,
//! naming the field, so a scene from a game's mod folder cannot read what the game does not allow, and Bevy's own
//! unapproved-path protection stays on for everything else.
//!
//! The loaders share the `ron` extension; Bevy picks the one of the asset type asked for
//! (`asset_server.load::<SceneAsset>("scenes/calm.ron")`). A scene's clip and leaf files are read through the asset
//! server too (so editing one reloads the scene), then the leaves are built from the scene's folder on disk.

use std::marker::PhantomData;
use std::path::{Component, Path, PathBuf};

use bevy::asset::io::Reader;
use bevy::asset::io::file::FileAssetReader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::prelude::*;

use super::ActiveScene;
use crate::audio::{ANALYSER_VERSION, MusicAnalysis};
use crate::example::ExampleClip;
use crate::files::{self, FileError};
use crate::leaf::LeafDrawing;
use crate::scene::{ReadFiles, Scene, SceneError, SceneLeaves};

/// Why an asset did not load. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file cannot be read (or a file it names).
    #[error("{path}: cannot read: {message}")]
    Read {
        /// The asset path.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The file does not parse, or its content is invalid (`file:line:column: message` where known).
    #[error(transparent)]
    File(#[from] FileError),
    /// The scene names a file outside the asset folder.
    #[error("{path}: field `{field}`: `{name}` lies outside the asset folder (a scene reaches only files inside it)")]
    Outside {
        /// The scene's asset path.
        path: PathBuf,
        /// The field naming the file.
        field: String,
        /// The name as written.
        name: String,
    },
    /// The scene parses but its leaves cannot be built (every problem, by field).
    #[error("{path}: {source}")]
    Scene {
        /// The scene's asset path.
        path: PathBuf,
        /// The problems.
        source: SceneError,
    },
}

/// A scene and its built leaves.
#[derive(Asset, TypePath, Clone)]
pub struct SceneAsset {
    /// The scene as written.
    pub scene: Scene,
    /// Its leaves, ready for the plugin.
    pub handle: ActiveScene,
}

/// An example clip.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct ClipAsset(pub ExampleClip);

/// A leaf drawing.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct LeafDrawingAsset(pub LeafDrawing);

/// A cached music analysis.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct MusicAnalysisAsset(pub MusicAnalysis);

/// The scene the plugin plays: once (and whenever) the asset has loaded, its leaves replace the current ones.
#[derive(Resource, Debug, Clone)]
pub struct LeafScene(pub Handle<SceneAsset>);

/// Loads scenes: parse (located errors), read the files the scene names, build the leaves.
#[derive(TypePath)]
pub struct SceneLoader {
    /// The asset folder on disk, which scene paths are relative to.
    pub root: PathBuf,
}

/// An asset read from one file of its own: parsed (and checked) from the file's bytes, errors against the file.
pub trait FileAsset: Asset + Sized {
    /// The file extensions it loads from, the most specific first.
    const EXTENSIONS: &'static [&'static str];
    /// Parses the file's bytes (`path` for messages).
    fn parse(bytes: &[u8], path: &Path) -> Result<Self, FileError>;
}

/// Loads any [`FileAsset`]: the one loader of clips, leaf drawings and cached analyses.
#[derive(TypePath)]
pub struct FileLoader<A: FileAsset>(PhantomData<fn() -> A>);

impl<A: FileAsset> Default for FileLoader<A> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

/// Loads example clips.
pub type ClipLoader = FileLoader<ClipAsset>;
/// Loads leaf drawings.
pub type LeafDrawingLoader = FileLoader<LeafDrawingAsset>;
/// Loads cached music analyses.
pub type MusicAnalysisLoader = FileLoader<MusicAnalysisAsset>;

impl FileAsset for ClipAsset {
    const EXTENSIONS: &'static [&'static str] = &["clip.ron", "ron"];
    fn parse(bytes: &[u8], path: &Path) -> Result<Self, FileError> {
        Ok(Self(files::parse_validated(utf8(bytes, path)?, path)?))
    }
}

impl FileAsset for LeafDrawingAsset {
    const EXTENSIONS: &'static [&'static str] = &["leaf.ron", "svg", "ron"];
    fn parse(bytes: &[u8], path: &Path) -> Result<Self, FileError> {
        Ok(Self(LeafDrawing::parse(utf8(bytes, path)?, path)?))
    }
}

impl FileAsset for MusicAnalysisAsset {
    const EXTENSIONS: &'static [&'static str] = &["analysis.json", "json"];
    fn parse(bytes: &[u8], path: &Path) -> Result<Self, FileError> {
        Ok(Self(parse_analysis(bytes, path)?))
    }
}

fn utf8<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str, FileError> {
    std::str::from_utf8(bytes).map_err(|e| FileError::new(path, format!("not UTF-8 text: {e}")))
}

async fn read_bytes(reader: &mut dyn Reader, path: &Path) -> Result<Vec<u8>, LoadError> {
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).await.map_err(|e| LoadError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(bytes)
}

/// Parses a cached analysis (JSON), with the line and column of a syntax or type error.
pub fn parse_analysis(bytes: &[u8], path: &Path) -> Result<MusicAnalysis, FileError> {
    let analysis: MusicAnalysis = serde_json::from_slice(bytes).map_err(|e| FileError {
        path: path.to_path_buf(),
        position: Some((e.line(), e.column())),
        message: e.to_string(),
    })?;
    if analysis.analyser_version != ANALYSER_VERSION {
        return Err(FileError::new(
            path,
            format!(
                "made by analyser version {}, this build reads version {ANALYSER_VERSION}",
                analysis.analyser_version
            ),
        ));
    }
    Ok(analysis)
}

/// The asset path of `name`, a file named by a scene in asset folder `dir`: `dir/name` with `.` and `..` resolved;
/// none for an absolute name or one that leaves the asset folder.
pub fn asset_path(dir: &Path, name: &str) -> Option<PathBuf> {
    let mut out = PathBuf::new();
    for c in dir.join(name).components() {
        match c {
            Component::Normal(part) => out.push(part),
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    return None;
                }
            }
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    Some(out)
}

impl SceneLoader {
    /// Reads a file the scene names (a clip or a drawing), through the asset server so it is a dependency.
    async fn read_named(&self, ctx: &mut LoadContext<'_>, field: &str, path: &Path) -> Result<Vec<u8>, LoadError> {
        Ok(ctx
            .read_asset_bytes(path.to_path_buf())
            .await
            .map_err(|e| FileError::new(ctx.path().path(), format!("field `{field}`: {e}")))?)
    }
}

impl AssetLoader for SceneLoader {
    type Asset = SceneAsset;
    type Settings = ();
    type Error = LoadError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<SceneAsset, LoadError> {
        let path = ctx.path().path().to_path_buf();
        let bytes = read_bytes(reader, &path).await?;
        let scene = Scene::parse(utf8(&bytes, &path)?, &path)?;
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let mut resolved = Vec::new();
        for (field, name) in scene.named_files() {
            let Some(at) = asset_path(&dir, name) else {
                return Err(LoadError::Outside {
                    path,
                    field,
                    name: name.to_owned(),
                });
            };
            resolved.push((field, name.to_owned(), at));
        }
        // The clips and drawings are read here, through the asset reader, once: their errors carry their own line
        // and column, and the build takes them as read.
        let mut read = ReadFiles::default();
        for (field, name, at) in &resolved {
            if field.ends_with(".example") {
                let clip = ClipAsset::parse(&self.read_named(ctx, field, at).await?, at)?;
                read.clips.insert(name.clone(), clip.0);
            } else if field.ends_with(".leaf") {
                let drawing = LeafDrawingAsset::parse(&self.read_named(ctx, field, at).await?, at)?;
                read.drawings.insert(name.clone(), drawing.0);
            }
        }
        let leaves =
            SceneLeaves::build_with(&scene, &self.root.join(&dir), &read).map_err(|source| LoadError::Scene {
                path: path.clone(),
                source,
            })?;
        let mut handle = ActiveScene::new(&scene, leaves);
        // The music as the asset server names it, for the audio backend to load.
        if let (Some(music), Some((_, _, at))) =
            (&mut handle.music, resolved.iter().find(|(f, _, _)| f == "music.path"))
        {
            music.path = at.to_string_lossy().replace('\\', "/");
        }
        Ok(SceneAsset { scene, handle })
    }

    fn extensions(&self) -> &[&str] {
        &["scene.ron", "ron"]
    }
}

impl<A: FileAsset> AssetLoader for FileLoader<A> {
    type Asset = A;
    type Settings = ();
    type Error = LoadError;

    async fn load(&self, reader: &mut dyn Reader, _: &(), ctx: &mut LoadContext<'_>) -> Result<A, LoadError> {
        let path = ctx.path().path().to_path_buf();
        let bytes = read_bytes(reader, &path).await?;
        Ok(A::parse(&bytes, &path)?)
    }

    fn extensions(&self) -> &[&str] {
        A::EXTENSIONS
    }
}

/// The asset folder on disk of the default source, as `AssetPlugin` configured it.
fn asset_root(app: &App) -> PathBuf {
    let file_path = app
        .get_added_plugins::<AssetPlugin>()
        .first()
        .map(|p| p.file_path.clone())
        .unwrap_or_else(|| "assets".into());
    FileAssetReader::get_base_path().join(file_path)
}

/// Registers the asset types, their loaders and the system that applies a loaded [`LeafScene`].
pub(super) fn register(app: &mut App) {
    let root = asset_root(app);
    app.init_asset::<SceneAsset>()
        .init_asset::<ClipAsset>()
        .init_asset::<LeafDrawingAsset>()
        .init_asset::<MusicAnalysisAsset>()
        .register_asset_loader(SceneLoader { root })
        .register_asset_loader(ClipLoader::default())
        .register_asset_loader(LeafDrawingLoader::default())
        .register_asset_loader(MusicAnalysisLoader::default())
        .add_systems(
            Update,
            apply_scene
                .before(super::LeafSongSet::Clock)
                .run_if(resource_exists::<LeafScene>),
        );
}

/// Puts the loaded scene into play: on its first load, on a reload (hot reload), or when [`LeafScene`] changes.
fn apply_scene(
    source: Res<LeafScene>,
    scenes: Res<Assets<SceneAsset>>,
    mut events: MessageReader<AssetEvent<SceneAsset>>,
    mut commands: Commands,
) {
    let id = source.0.id();
    let reloaded = events
        .read()
        .any(|e| e.is_loaded_with_dependencies(id) || e.is_modified(id));
    if (reloaded || source.is_changed())
        && let Some(asset) = scenes.get(id)
    {
        commands.insert_resource(asset.handle.clone());
    }
}
