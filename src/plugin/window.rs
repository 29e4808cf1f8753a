//! The windowed runtime (feature `window`): leaves drawn as `Mesh2d`, music played with bevy_audio.
