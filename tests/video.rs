//! Video output: the MP4's streams and durations (ffprobe), the transparent MOV's alpha, the animated preview
//! without ffmpeg, no partial output after a failure or Ctrl-C, bad flags, and motion blur.
//!
//! Tests that need ffmpeg print why they skip when it is missing (`.ci/run` installs it). A machine without ffmpeg
//! is simulated with an empty PATH (the binary is started by its full path).

mod common;

use common::{leafsong_with_path as leafsong, require_tools, test_song};

use std::path::{Path, PathBuf};
use std::process::Command;

use leafsong::render::{self, FrameSettings};
use leafsong::scene::{Scene, SceneLeaves};

fn music() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/music/falling_light.ogg")
}

/// A small scene with the bundled music from `offset`, `seconds` long, written into `dir`.
fn small_scene(dir: &Path, seconds: f64, music_path: &Path, offset: f64) -> PathBuf {
    let text = format!(
        r#"(
    canvas: (size: (160, 90), center: (0.0, -2.0), view_height: 6.0),
    fps: 30.0,
    duration: {seconds},
    seed: 3,
    music: Some((path: "{}", offset: {offset})),
    groups: [(example: "flutter_gentle", leaf: "maple", spawn: AtStart, count: 3, spread: (3.0, 0.5),
              trend: (kind: Polyline, points: [(0.0, 1.0), (0.5, -8.0)]))],
)"#,
        music_path.display()
    );
    let path = dir.join("small.ron");
    std::fs::write(&path, text).unwrap();
    path
}

/// Whether the test must stop here for want of ffmpeg (a skip locally, a failure under `CI=true`).
fn skip_without_ffmpeg(test: &str) -> bool {
    !require_tools(
        &["ffmpeg", "ffprobe"],
        &format!("{test} needs it; apt-get install ffmpeg, .ci/run installs it"),
    )
}

fn ffprobe(file: &Path) -> serde_json::Value {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-show_streams",
            "-show_format",
            "-of",
            "json",
        ])
        .arg(file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_str().and_then(|s| s.parse().ok()).unwrap_or(f64::NAN)
}

/// Names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    n.sort();
    n
}

#[test]
fn mp4_has_one_video_and_one_audio_stream_of_the_scene_duration() {
    if skip_without_ffmpeg("mp4_has_one_video_and_one_audio_stream_of_the_scene_duration") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Starting 30 s into a 35.5 s song: the audio runs out after 5.5 s and is padded to the scene's 7 s.
    for (offset, seconds) in [(2.0, 3.0), (30.0, 7.0)] {
        let scene = small_scene(dir.path(), seconds, &music(), offset);
        let out = leafsong(
            &["render", scene.to_str().unwrap(), "-o", "v.mp4", "--force"],
            dir.path(),
            None,
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("v.mp4") && stdout.contains("H.264"), "{stdout}");
        let v = ffprobe(&dir.path().join("v.mp4"));
        let streams = v["streams"].as_array().unwrap();
        assert_eq!(streams.len(), 2, "{v}");
        let video: Vec<_> = streams.iter().filter(|s| s["codec_type"] == "video").collect();
        let audio: Vec<_> = streams.iter().filter(|s| s["codec_type"] == "audio").collect();
        assert_eq!((video.len(), audio.len()), (1, 1), "{v}");
        assert_eq!(video[0]["codec_name"], "h264");
        assert_eq!(video[0]["pix_fmt"], "yuv420p");
        assert_eq!(
            (video[0]["width"].as_u64(), video[0]["height"].as_u64()),
            (Some(160), Some(90))
        );
        assert_eq!(num(&video[0]["nb_read_frames"]), seconds * 30.0);
        assert!((num(&video[0]["duration"]) - seconds).abs() < 0.04, "{v}");
        assert_eq!(audio[0]["codec_name"], "aac");
        // AAC works in 1024-sample packets: the track ends within one packet (23 ms at 44.1 kHz) of the video.
        assert!((num(&audio[0]["duration"]) - seconds).abs() < 0.05, "{v}");
        assert!((num(&v["format"]["duration"]) - seconds).abs() < 0.05, "{v}");
    }
    // Only the video is left in the folder: no temporary files.
    assert_eq!(names(dir.path()), ["small.ron", "v.mp4"]);
}

#[test]
fn a_transparent_render_makes_a_prores_mov_with_alpha() {
    if skip_without_ffmpeg("a_transparent_render_makes_a_prores_mov_with_alpha") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = small_scene(dir.path(), 1.0, &music(), 0.0);
    let out = leafsong(
        &["render", scene.to_str().unwrap(), "--transparent", "-o", "out"],
        dir.path(),
        None,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = ffprobe(&dir.path().join("out/small.mov"));
    let streams = v["streams"].as_array().unwrap();
    assert_eq!(streams.len(), 2, "{v}");
    assert_eq!(streams[0]["codec_name"], "prores");
    assert_eq!(streams[0]["pix_fmt"], "yuva444p12le", "{v}");
    assert_eq!(num(&streams[0]["nb_read_frames"]), 30.0);
    // H.264 has no alpha: asking for it is an error, not a silently opaque file.
    let bad = leafsong(
        &[
            "render",
            scene.to_str().unwrap(),
            "--transparent",
            "--format",
            "mp4",
            "-o",
            "x",
        ],
        dir.path(),
        None,
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("alpha"));
}

#[test]
fn without_ffmpeg_png_frames_and_an_animated_preview_with_every_third_frame() {
    let dir = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let scene = small_scene(dir.path(), 2.0, &music(), 0.0);
    let out = leafsong(
        &["render", scene.to_str().unwrap(), "-o", "out"],
        dir.path(),
        Some(empty.path()),
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("install it") && stdout.contains("ffmpeg"), "{stdout}");
    let files = names(&dir.path().join("out"));
    assert_eq!(files.len(), 61, "{files:?}");
    assert_eq!(files[0], "frame_00000.png");
    assert_eq!(files[60], "preview.png");
    // The preview: an APNG of every third frame (30 fps shown at 10), 160 px wide.
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(dir.path().join("out/preview.png")).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (160, 90));
    let control = info.animation_control().expect("an animated PNG");
    assert_eq!(control.num_frames, 20);
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut decoded = 0;
    while reader.next_frame(&mut buf).is_ok() {
        decoded += 1;
    }
    assert_eq!(decoded, 20);
    // Asking for MP4 explicitly without ffmpeg is a clear error.
    let mp4 = leafsong(
        &["render", scene.to_str().unwrap(), "-o", "a.mp4"],
        dir.path(),
        Some(empty.path()),
    );
    assert_eq!(mp4.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&mp4.stderr).contains("install"), "{mp4:?}");
}

/// A stand-in ffmpeg that reads a little of its input, writes half a file where it was told to, and fails.
fn failing_ffmpeg(dir: &Path) {
    let script = dir.join("ffmpeg");
    std::fs::write(
        &script,
        "#!/bin/sh\n[ \"$1\" = -version ] && exit 0\nfor last; do :; done\n/usr/bin/head -c 100000 >/dev/null\n\
         printf 'half a video' > \"$last\"\necho 'Conversion failed: disk on fire' >&2\nexit 1\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_failing_encoder_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let bin = tempfile::tempdir().unwrap();
    failing_ffmpeg(bin.path());
    let scene = small_scene(dir.path(), 2.0, &music(), 0.0);
    let out = leafsong(
        &["render", scene.to_str().unwrap(), "-o", "out"],
        dir.path(),
        Some(bin.path()),
    );
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("ffmpeg failed") && stderr.contains("disk on fire"),
        "{stderr}"
    );
    assert_eq!(names(&dir.path().join("out")), Vec::<String>::new());
    // And with the real ffmpeg: a music file that is not audio. Music sync decodes the music before any frame is
    // drawn, so this is bad input (exit 2) named with the file, and nothing is written.
    if skip_without_ffmpeg("a_failing_encoder_leaves_no_partial_file (real ffmpeg part)") {
        return;
    }
    std::fs::write(dir.path().join("noise.ogg"), b"not audio at all").unwrap();
    let scene = small_scene(dir.path(), 2.0, &dir.path().join("noise.ogg"), 0.0);
    let out = leafsong(&["render", scene.to_str().unwrap(), "-o", "out2"], dir.path(), None);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("noise.ogg"), "{out:?}");
    assert_eq!(names(&dir.path().join("out2")), Vec::<String>::new());
}

#[test]
fn ctrl_c_or_sigterm_stops_the_render_and_removes_its_temporary_files() {
    // SIGTERM is what a farm manager sends to a task it cancels.
    for signal in ["-INT", "-TERM"] {
        let dir = tempfile::tempdir().unwrap();
        let empty = tempfile::tempdir().unwrap();
        // The default scene at full HD without ffmpeg: PNG frames, long enough to interrupt.
        let mut child = Command::new(env!("CARGO_BIN_EXE_leafsong"))
            .args(["render", "--size", "1920x1080", "-o", "out"])
            .current_dir(dir.path())
            .env("PATH", empty.path())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for frames to be written into the staging folder, then interrupt.
        let out = dir.path().join("out");
        let started = std::time::Instant::now();
        while !names(&out)
            .iter()
            .filter(|n| n.ends_with(".part"))
            .any(|n| !names(&out.join(n)).is_empty())
        {
            assert!(started.elapsed().as_secs() < 120, "no frames staged");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let killed = Command::new("/bin/kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{signal}");
        assert_eq!(names(&out), Vec::<String>::new(), "{signal}: nothing left behind");
    }
}

#[test]
fn ctrl_c_during_an_mp4_removes_the_partial_video() {
    if skip_without_ffmpeg("ctrl_c_during_an_mp4_removes_the_partial_video") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_leafsong"))
        .args(["render", "--size", "1920x1080", "-o", "out", "--quiet"])
        .current_dir(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until ffmpeg has started writing the temporary video, then interrupt leafsong (not ffmpeg).
    let out = dir.path().join("out");
    let started = std::time::Instant::now();
    while !names(&out)
        .iter()
        .any(|n| n.ends_with(".part") && std::fs::metadata(out.join(n)).is_ok_and(|m| m.len() > 0))
    {
        assert!(started.elapsed().as_secs() < 120, "no video started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let killed = Command::new("/bin/kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130), "{output:?}");
    assert!(String::from_utf8_lossy(&output.stderr).contains("interrupted"));
    assert_eq!(names(&out), Vec::<String>::new(), "nothing left behind");
}

#[test]
fn bad_music_and_flags_are_named_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let scene = small_scene(dir.path(), 1.0, &dir.path().join("missing.ogg"), 0.0);
    let out = leafsong(&["render", scene.to_str().unwrap(), "-o", "out"], dir.path(), None);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("music.path") && stderr.contains("missing.ogg"),
        "{stderr}"
    );
    let scene = small_scene(dir.path(), 1.0, &music(), -1.0);
    let out = leafsong(&["render", scene.to_str().unwrap(), "-o", "out"], dir.path(), None);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("music.offset"), "{out:?}");
    // The embedded default scene's music is extracted for the whole run (export builds the scene too).
    let out = leafsong(&["export", "--frames", "0..2", "-o", "p.json"], dir.path(), None);
    assert!(out.status.success(), "{out:?}");
    let out = leafsong(
        &["render", "--frames", "0..3", "--format", "mp4", "-o", "out"],
        dir.path(),
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--frames"), "{out:?}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn motion_blur_averages_subframes_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::load(&small_scene(dir.path(), 2.0, &music(), 0.0)).unwrap();
    let leaves = SceneLeaves::build(&scene, dir.path()).unwrap();
    let settings = FrameSettings {
        size: (160, 90),
        fps: 30.0,
        transparent: false,
    };
    let sharp = render::frame(&leaves, &scene.canvas, &settings, 20);
    assert_eq!(render::frame_blurred(&leaves, &scene.canvas, &settings, 20, 1), sharp);
    let blurred = render::frame_blurred(&leaves, &scene.canvas, &settings, 20, 6);
    assert_eq!(blurred, render::frame_blurred(&leaves, &scene.canvas, &settings, 20, 6));
    let differing = sharp
        .pixels()
        .iter()
        .zip(blurred.pixels())
        .filter(|(a, b)| a != b)
        .count();
    // Moving leaves smear, the background stays: some pixels change, most do not.
    assert!(differing > 20 && differing < 160 * 90 / 4, "{differing}");
}

/// The streams of a file by type: (codec_name, duration) of each.
fn streams(probe: &serde_json::Value, kind: &str) -> Vec<String> {
    probe["streams"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["codec_type"] == kind)
        .map(|s| s["codec_name"].as_str().unwrap_or("").to_string())
        .collect()
}

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\n{}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The bytes of frames `range` in `dir`.
fn frame_bytes(dir: &Path, range: std::ops::Range<usize>) -> Vec<Vec<u8>> {
    range
        .map(|k| std::fs::read(dir.join(render::frame_name(k))).unwrap())
        .collect()
}

#[test]
fn music_alone_renders_the_whole_song_and_its_scene_renders_the_same_frames() {
    if skip_without_ffmpeg("music_alone_renders_the_whole_song") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(song) = test_song(d, "song.ogg", 4.0) else {
        return;
    };
    let out = leafsong(
        &[
            "render",
            "--music",
            "song.ogg",
            "-o",
            "v.mp4",
            "--size",
            "480x270",
            "--scene-out",
            "v.ron",
            "--quiet",
        ],
        d,
        None,
    );
    ok(&out);
    let probe = ffprobe(&d.join("v.mp4"));
    assert_eq!(streams(&probe, "video"), ["h264"]);
    assert_eq!(streams(&probe, "audio"), ["aac"]);
    let song_len = num(&ffprobe(&song)["format"]["duration"]);
    let video_len = num(&probe["format"]["duration"]);
    assert!(
        (video_len - song_len).abs() < 0.5,
        "video {video_len} s, song {song_len} s"
    );
    // The scene checks clean from any folder (its music path is absolute) and renders the same frames.
    let scene = std::fs::read_to_string(d.join("v.ron")).unwrap();
    let check = leafsong(&["check", "v.ron"], d, None);
    ok(&check);
    assert!(
        scene.contains(&std::fs::canonicalize(&song).unwrap().display().to_string()),
        "{scene}"
    );
    ok(&leafsong(
        &[
            "render", "--music", "song.ogg", "--size", "480x270", "--frames", "90..93", "-o", "a", "--quiet",
        ],
        d,
        None,
    ));
    ok(&leafsong(
        &["render", "v.ron", "--frames", "90..93", "-o", "b", "--quiet"],
        d,
        None,
    ));
    let (a, b) = (frame_bytes(&d.join("a"), 90..93), frame_bytes(&d.join("b"), 90..93));
    assert!(a == b, "the --music run and its written scene give the same frames");
    // Leaves are on screen by then.
    let first = image::load(&d.join("a").join(render::frame_name(90)));
    assert!(
        first.iter().collect::<std::collections::HashSet<_>>().len() > 20,
        "frame 90 shows leaves"
    );
}

/// The pixels of a PNG as RGBA words.
mod image {
    pub fn load(path: &std::path::Path) -> Vec<u32> {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf[..info.buffer_size()]
            .chunks(info.color_type.samples())
            .map(|p| p.iter().fold(0u32, |w, b| (w << 8) | *b as u32))
            .collect()
    }
}

#[test]
fn webm_and_gif_outputs_probe_as_vp9_with_opus_and_a_soundless_gif() {
    if skip_without_ffmpeg("webm_and_gif_outputs") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(_) = test_song(d, "song.wav", 2.0) else { return };
    let args = |o: &'static str| {
        [
            "render",
            "--music",
            "song.wav",
            "-o",
            o,
            "--size",
            "160x90",
            "--quality",
            "low",
            "--quiet",
        ]
    };
    ok(&leafsong(&args("v.webm"), d, None));
    let webm = ffprobe(&d.join("v.webm"));
    assert_eq!(streams(&webm, "video"), ["vp9"]);
    assert_eq!(streams(&webm, "audio"), ["opus"]);
    let said = ok(&leafsong(&args("v.gif"), d, None));
    assert!(said.contains("a GIF has no sound"), "{said}");
    let gif = ffprobe(&d.join("v.gif"));
    assert_eq!(streams(&gif, "video"), ["gif"]);
    assert!(streams(&gif, "audio").is_empty());
    // --format names the kind when the name does not.
    ok(&leafsong(
        &[
            "render", "--music", "song.wav", "--format", "webm", "-o", "out", "--size", "160x90", "--quiet",
        ],
        d,
        None,
    ));
    assert!(d.join("out/song.webm").is_file());
}

#[test]
fn a_bad_song_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("song.mp3"), b"this is not audio at all, just text").unwrap();
    let out = leafsong(
        &[
            "render",
            "--music",
            "song.mp3",
            "-o",
            "v.mp4",
            "--scene-out",
            "v.ron",
            "--quiet",
        ],
        d,
        None,
    );
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("song.mp3"), "{err}");
    assert_eq!(names(d), ["song.mp3"]);
    let missing = leafsong(&["render", "--music", "nothing.ogg", "-o", "v.mp4"], d, None);
    assert_eq!(missing.status.code(), Some(2));
    assert_eq!(names(d), ["song.mp3"]);
    // Flags that make a scene need --music.
    assert_eq!(leafsong(&["render", "--style", "calm"], d, None).status.code(), Some(2));
}

#[test]
fn a_scene_with_another_song_keeps_its_groups_and_lasts_the_song() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(song) = test_song(d, "song.wav", 3.0) else {
        return;
    };
    let scene = small_scene(d, 1.0, &music(), 2.0);
    ok(&leafsong(
        &[
            "render",
            scene.to_str().unwrap(),
            "--music",
            "song.wav",
            "--scene-out",
            "s2.ron",
            "--frames",
            "0..2",
            "-o",
            "f",
            "--quiet",
        ],
        d,
        None,
    ));
    let before = Scene::load(&scene).unwrap();
    let after = Scene::load(&d.join("s2.ron")).unwrap();
    assert_eq!(after.groups, before.groups);
    let m = after.music.unwrap();
    assert_eq!(Path::new(&m.path), std::fs::canonicalize(&song).unwrap());
    assert_eq!(m.offset, 0.0);
    assert!((after.duration - 3.0).abs() < 0.6, "{}", after.duration);
    assert_eq!(names(&d.join("f")).len(), 2);
}
