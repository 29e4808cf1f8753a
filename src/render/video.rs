//! Video output: frames rendered in parallel, in chunks, and piped in order as raw RGBA to an `ffmpeg` process that
//! encodes them (H.264 in MP4 with the music as AAC, VP9 in WebM with it as Opus, a GIF without it, or ProRes 4444
//! with alpha in MOV), at a [`Quality`] preset; and, for machines without ffmpeg, an animated PNG preview.
//!
//! Every output is first written under a temporary name in its own folder ([`Pending`]) and renamed when complete,
//! so a failure or an interrupted run (the `cancel` flag, set by the CLI's Ctrl-C handler) leaves no partial file.

use std::ffi::OsString;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use rayon::prelude::*;
use tiny_skia::Pixmap;

use super::Shot;

/// A video or preview that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// No `ffmpeg` on the PATH.
    #[error("ffmpeg is not on the PATH: install it (`apt-get install ffmpeg`, `brew install ffmpeg`) for video output")]
    NoFfmpeg,
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// ffmpeg stopped with an error.
    #[error("ffmpeg failed ({status}): {log}")]
    Ffmpeg {
        /// Its exit status.
        status: String,
        /// The end of what it printed.
        log: String,
    },
    /// The animated preview could not be encoded.
    #[error("{}: cannot encode the preview: {message}", path.display())]
    Preview {
        /// The preview file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The run was cancelled (Ctrl-C).
    #[error("interrupted")]
    Cancelled,
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> VideoError + '_ {
    move |source| VideoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// An output being written under a temporary name beside its destination (same folder, so the final rename is
/// atomic). Dropped without [`Pending::commit`], it removes the temporary file or folder.
#[derive(Debug)]
pub struct Pending {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl Pending {
    /// A temporary name for `dest` (`.NAME.PID.part` in its folder, which is created).
    pub fn new(dest: &Path) -> Result<Self, VideoError> {
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir).map_err(io_at(&dir))?;
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        Ok(Self {
            tmp: dir.join(format!(".{name}.{}.part", std::process::id())),
            dest: dest.to_path_buf(),
            committed: false,
        })
    }

    /// The temporary path to write.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Renames the temporary file to its destination.
    pub fn commit(mut self) -> Result<PathBuf, VideoError> {
        std::fs::rename(&self.tmp, &self.dest).map_err(io_at(&self.dest))?;
        self.committed = true;
        Ok(self.dest.clone())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.committed {
            // Whichever it is; the other call fails harmlessly.
            let _ = std::fs::remove_file(&self.tmp);
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Video codecs leafsong asks ffmpeg for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// H.264 (libx264, yuv420p) in MP4: plays everywhere.
    H264,
    /// VP9 (libvpx-vp9, yuv420p) in WebM, the music as Opus: for the web. Slower to encode than H.264.
    Vp9,
    /// An animated GIF (palettegen/paletteuse), no sound: for chats and previews; reduced in size and frame rate
    /// ([`Codec::gif_limits`]).
    Gif,
    /// ProRes 4444 with alpha (yuva444p10le) in QuickTime MOV: for compositing.
    ProRes4444,
}

impl Codec {
    /// The file extension of its container.
    pub fn extension(self) -> &'static str {
        match self {
            Codec::H264 => "mp4",
            Codec::Vp9 => "webm",
            Codec::Gif => "gif",
            Codec::ProRes4444 => "mov",
        }
    }

    /// Whether its container carries the music.
    pub fn has_audio(self) -> bool {
        !matches!(self, Codec::Gif)
    }

    /// A GIF's largest width, pixels, and frame rate at `quality`: a GIF stores 256 colours a frame with LZW only,
    /// so full-size, full-rate GIFs are tens of megabytes.
    pub fn gif_limits(quality: Quality) -> (u32, f64) {
        match quality {
            Quality::Low => (320, 10.0),
            Quality::Medium => (480, 12.5),
            Quality::High => (640, 15.0),
        }
    }

    /// What it is, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            Codec::H264 => "H.264 MP4",
            Codec::Vp9 => "VP9 WebM",
            Codec::Gif => "GIF, no sound",
            Codec::ProRes4444 => "ProRes 4444 MOV with alpha",
        }
    }
}

/// Encoder presets: size against fidelity and encoding time. ProRes 4444 has one quality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Quality {
    /// Small files, fast: H.264 CRF 28, VP9 CRF 40, GIF 320 px at 10 fps.
    Low,
    /// The default: H.264 CRF 20 (veryfast), VP9 CRF 33 (realtime), GIF 480 px at 12.5 fps.
    #[default]
    Medium,
    /// Near-transparent: H.264 CRF 16 (preset medium), VP9 CRF 24 (good, cpu-used 4), GIF 640 px at 15 fps.
    High,
}

/// Music to mux under the frames.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioTrack {
    /// The audio file (anything ffmpeg reads).
    pub path: PathBuf,
    /// Seconds into the audio at which the video starts.
    pub offset: f64,
}

/// What ffmpeg is asked to make.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSpec {
    /// Frame size, pixels.
    pub size: (u32, u32),
    /// Frames per second.
    pub fps: f64,
    /// Number of frames piped.
    pub frames: usize,
    /// The codec.
    pub codec: Codec,
    /// The encoder preset.
    pub quality: Quality,
    /// Music, cut to the video: from `offset`, as long as the video, padded with silence if it ends sooner.
    pub audio: Option<AudioTrack>,
}

impl VideoSpec {
    /// Length of the video, seconds.
    pub fn duration(&self) -> f64 {
        self.frames as f64 / self.fps
    }
}

/// Whether `ffmpeg` runs.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// ffmpeg's arguments: raw RGBA frames on stdin, the music as a second input, written to `out`.
pub fn ffmpeg_args(spec: &VideoSpec, out: &Path) -> Vec<OsString> {
    let (w, h) = spec.size;
    let duration = format!("{:.6}", spec.duration());
    let mut a: Vec<OsString> = Vec::new();
    let mut push = |items: &[&str]| a.extend(items.iter().map(OsString::from));
    push(&["-hide_banner", "-loglevel", "error", "-nostdin", "-y"]);
    push(&["-f", "rawvideo", "-pix_fmt", "rgba", "-s", &format!("{w}x{h}")]);
    push(&["-framerate", &format!("{}", spec.fps), "-i", "pipe:0"]);
    if let Some(audio) = spec.audio.as_ref().filter(|_| spec.codec.has_audio()) {
        push(&["-ss", &format!("{:.6}", audio.offset.max(0.0)), "-t", &duration, "-i"]);
        a.push(audio.path.clone().into_os_string());
    }
    let mut push = |items: &[&str]| a.extend(items.iter().map(OsString::from));
    push(&["-map", "0:v"]);
    // yuv420p needs even sides: an odd size gets one padding row or column rather than an error. The frames are
    // sRGB; converting with the BT.709 matrix and saying so lets players show the colours as rendered (untagged HD
    // video is often decoded as BT.709 while ffmpeg converts as BT.601).
    let yuv = || {
        let pad = if w % 2 == 1 || h % 2 == 1 {
            "pad=ceil(iw/2)*2:ceil(ih/2)*2,"
        } else {
            ""
        };
        format!("{pad}scale=out_color_matrix=bt709:out_range=tv")
    };
    let tags = [
        "-colorspace",
        "bt709",
        "-color_primaries",
        "bt709",
        "-color_trc",
        "bt709",
    ];
    let q = spec.quality;
    match spec.codec {
        Codec::H264 => {
            push(&["-vf", &yuv()]);
            push(&tags);
            // CRF: x264's constant quality, 18-28 the usual range (lower is better); presets trade time for size.
            let (crf, preset) = match q {
                Quality::Low => ("28", "veryfast"),
                Quality::Medium => ("20", "veryfast"),
                Quality::High => ("16", "medium"),
            };
            push(&["-c:v", "libx264", "-preset", preset, "-crf", crf, "-pix_fmt", "yuv420p"]);
        }
        Codec::Vp9 => {
            push(&["-vf", &yuv()]);
            push(&tags);
            // Constant quality (`-b:v 0 -crf`, the libvpx-vp9 mode ffmpeg's wiki recommends); realtime deadline
            // and cpu-used 8 keep it usable on a laptop, `high` takes the slower good-quality path.
            let (crf, deadline, cpu) = match q {
                Quality::Low => ("40", "realtime", "8"),
                Quality::Medium => ("33", "realtime", "8"),
                Quality::High => ("24", "good", "4"),
            };
            push(&[
                "-c:v",
                "libvpx-vp9",
                "-b:v",
                "0",
                "-crf",
                crf,
                "-deadline",
                deadline,
                "-cpu-used",
                cpu,
            ]);
            push(&["-row-mt", "1", "-pix_fmt", "yuv420p"]);
        }
        Codec::Gif => {
            // One palette for the whole clip from the frames' changing parts (stats_mode=diff), then ordered
            // dithering, which does not shimmer between frames (ffmpeg's palettegen and paletteuse filters).
            push(&[
                "-vf",
                "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer:bayer_scale=4",
            ]);
            push(&["-c:v", "gif", "-loop", "0"]);
        }
        Codec::ProRes4444 => push(&["-c:v", "prores_ks", "-profile:v", "4", "-pix_fmt", "yuva444p10le"]),
    }
    if spec.audio.is_some() && spec.codec.has_audio() {
        // Pad with silence, then cut at the video's end: the audio track is exactly as long as the video. The
        // last second (a quarter of a short video) fades out, since a scene rarely ends where its music does.
        let fade = (spec.duration() / 4.0).min(1.0);
        let filter = format!("apad,afade=t=out:st={:.6}:d={fade:.6}", spec.duration() - fade);
        // WebM takes Opus (or Vorbis), not AAC.
        let (codec, rate) = match spec.codec {
            Codec::Vp9 => ("libopus", "128k"),
            _ => ("aac", "192k"),
        };
        push(&["-map", "1:a", "-c:a", codec, "-b:a", rate, "-af", &filter]);
    }
    push(&["-t", &duration]);
    match spec.codec {
        Codec::H264 => push(&["-movflags", "+faststart", "-f", "mp4"]),
        Codec::Vp9 => push(&["-f", "webm"]),
        Codec::Gif => push(&["-f", "gif"]),
        Codec::ProRes4444 => push(&["-f", "mov"]),
    }
    a.push(out.as_os_str().to_owned());
    a
}

/// A pixmap's pixels as straight (not premultiplied) RGBA, what ffmpeg and PNG expect.
pub fn straight_rgba(pm: Pixmap) -> Vec<u8> {
    let mut data = pm.take();
    for px in data.chunks_exact_mut(4) {
        let a = px[3] as u32;
        if a != 255 && a != 0 {
            for c in &mut px[..3] {
                *c = ((*c as u32 * 255 + a / 2) / a).min(255) as u8;
            }
        }
    }
    data
}

/// Frames rendered together: enough for every core, few enough to keep memory small (1080p RGBA is 8 MB a frame).
fn chunk_len() -> usize {
    (2 * rayon::current_num_threads()).max(2)
}

/// Renders `range` of `shot` and encodes it with ffmpeg into `dest`, as `spec` says. Chunks of frames are rendered
/// in parallel on a producer thread while the previous chunk is written to ffmpeg in order, so rasterization and
/// encoding overlap. `progress(n)` is called after each frame written (n = frames so far). Returns `dest`.
pub fn encode(
    shot: &Shot,
    range: std::ops::Range<usize>,
    spec: &VideoSpec,
    dest: &Path,
    progress: &(dyn Fn(usize) + Sync),
    cancel: &AtomicBool,
) -> Result<PathBuf, VideoError> {
    let pending = Pending::new(dest)?;
    let mut child = Command::new("ffmpeg")
        .args(ffmpeg_args(spec, pending.path()))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => VideoError::NoFfmpeg,
            _ => VideoError::Io {
                path: "ffmpeg".into(),
                source: e,
            },
        })?;
    let (Some(mut stdin), Some(mut stderr)) = (child.stdin.take(), child.stderr.take()) else {
        let _ = child.kill();
        return Err(VideoError::Ffmpeg {
            status: "no pipes".into(),
            log: String::new(),
        });
    };
    // ffmpeg's messages, read on their own thread so a chatty ffmpeg never blocks on a full pipe.
    let log = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let frames: Vec<usize> = range.collect();
    let write_result: Result<(), VideoError> = std::thread::scope(|s| {
        // One chunk in the channel while the next renders: at most three chunks of frames exist at a time.
        let (tx, rx) = mpsc::sync_channel::<Vec<Vec<u8>>>(1);
        s.spawn(move || {
            for chunk in frames.chunks(chunk_len()) {
                if cancel.load(Ordering::Relaxed) {
                    break;
                }
                let data: Vec<Vec<u8>> = chunk.par_iter().map(|&k| straight_rgba(shot.frame(k))).collect();
                if tx.send(data).is_err() {
                    break; // the writer stopped
                }
            }
        });
        let mut written = 0;
        for data in rx {
            for f in data {
                if cancel.load(Ordering::Relaxed) {
                    return Err(VideoError::Cancelled);
                }
                stdin.write_all(&f).map_err(io_at(Path::new("ffmpeg's input")))?;
                written += 1;
                progress(written);
            }
        }
        if cancel.load(Ordering::Relaxed) {
            return Err(VideoError::Cancelled);
        }
        Ok(())
    });
    // Closing stdin tells ffmpeg the frames are done (or, after an error, makes it stop).
    drop(stdin);
    if write_result.is_err() {
        let _ = child.kill();
    }
    let status = child.wait().map_err(io_at(Path::new("ffmpeg")))?;
    let log = log.join().unwrap_or_default();
    if cancel.load(Ordering::Relaxed) {
        return Err(VideoError::Cancelled);
    }
    if !status.success() || write_result.is_err() {
        // ffmpeg's own message explains a broken pipe better than the pipe does.
        let log = log.trim();
        if !log.is_empty() || write_result.is_ok() {
            return Err(VideoError::Ffmpeg {
                status: status.to_string(),
                log: log
                    .chars()
                    .rev()
                    .take(2000)
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev()
                    .collect(),
            });
        }
        write_result?;
    }
    pending.commit()
}

/// Writes an animated PNG of `frames` (all of one size) shown at `fps`, looping, to `dest` (atomically).
pub fn write_apng(frames: &[Pixmap], fps: f64, dest: &Path) -> Result<PathBuf, VideoError> {
    let err = |e: png::EncodingError| VideoError::Preview {
        path: dest.to_path_buf(),
        message: e.to_string(),
    };
    let Some(first) = frames.first() else {
        return Err(VideoError::Preview {
            path: dest.to_path_buf(),
            message: "no frames".into(),
        });
    };
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, first.width(), first.height());
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        enc.set_animated(frames.len() as u32, 0).map_err(err)?;
        // The delay as a fraction of a second, in hundredths (APNG stores u16 / u16).
        enc.set_frame_delay((100.0 / fps).round().clamp(1.0, 65535.0) as u16, 100)
            .map_err(err)?;
        let mut w = enc.write_header().map_err(err)?;
        for pm in frames {
            w.write_image_data(&straight_rgba(pm.clone())).map_err(err)?;
        }
        w.finish().map_err(err)?;
    }
    crate::files::write_atomic(dest, &bytes).map_err(io_at(dest))?;
    Ok(dest.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(spec: &VideoSpec) -> Vec<String> {
        ffmpeg_args(spec, Path::new("out.part"))
            .into_iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn ffmpeg_gets_raw_frames_the_music_from_its_offset_and_the_video_length() {
        let spec = VideoSpec {
            size: (1920, 1080),
            fps: 30.0,
            frames: 90,
            codec: Codec::H264,
            quality: Quality::Medium,
            audio: Some(AudioTrack {
                path: "song.ogg".into(),
                offset: 12.5,
            }),
        };
        let a = args(&spec).join(" ");
        assert!(
            a.contains("-f rawvideo -pix_fmt rgba -s 1920x1080 -framerate 30 -i pipe:0"),
            "{a}"
        );
        assert!(a.contains("-ss 12.500000 -t 3.000000 -i song.ogg"), "{a}");
        assert!(
            a.contains("-c:v libx264 -preset veryfast") && a.contains("-pix_fmt yuv420p"),
            "{a}"
        );
        assert!(
            a.contains("-map 1:a -c:a aac") && a.contains("apad,afade=t=out:st=2.250000:d=0.750000"),
            "{a}"
        );
        assert!(a.ends_with("-t 3.000000 -movflags +faststart -f mp4 out.part"), "{a}");
        assert!(!a.contains("pad=ceil"), "even sizes need no padding: {a}");
        let odd = args(&VideoSpec {
            size: (321, 181),
            audio: None,
            ..spec.clone()
        })
        .join(" ");
        assert!(
            odd.contains("pad=ceil(iw/2)*2:ceil(ih/2)*2,") && !odd.contains("1:a"),
            "{odd}"
        );
        let mov = args(&VideoSpec {
            codec: Codec::ProRes4444,
            ..spec.clone()
        })
        .join(" ");
        assert!(mov.contains("prores_ks") && mov.contains("yuva444p10le") && mov.ends_with("-f mov out.part"));
        let webm = args(&VideoSpec {
            codec: Codec::Vp9,
            ..spec.clone()
        })
        .join(" ");
        assert!(
            webm.contains("-c:v libvpx-vp9 -b:v 0 -crf 33 -deadline realtime -cpu-used 8")
                && webm.contains("-c:a libopus")
                && webm.ends_with("-f webm out.part"),
            "{webm}"
        );
        let gif = args(&VideoSpec {
            codec: Codec::Gif,
            quality: Quality::Low,
            ..spec.clone()
        })
        .join(" ");
        assert!(
            gif.contains("palettegen")
                && gif.contains("paletteuse")
                && !gif.contains("song.ogg")
                && !gif.contains("1:a"),
            "a GIF has no sound: {gif}"
        );
        let high = args(&VideoSpec {
            quality: Quality::High,
            ..spec
        })
        .join(" ");
        assert!(high.contains("-preset medium -crf 16"), "{high}");
    }

    #[test]
    fn a_pending_output_is_removed_unless_committed() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("v.mp4");
        let p = Pending::new(&dest).unwrap();
        std::fs::write(p.path(), b"half").unwrap();
        drop(p);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let p = Pending::new(&dest).unwrap();
        std::fs::create_dir(p.path()).unwrap();
        std::fs::write(p.path().join("frame.png"), b"x").unwrap();
        drop(p);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let p = Pending::new(&dest).unwrap();
        std::fs::write(p.path(), b"whole").unwrap();
        assert_eq!(p.commit().unwrap(), dest);
        assert_eq!(std::fs::read(&dest).unwrap(), b"whole");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn straight_rgba_undoes_premultiplication() {
        let mut pm = Pixmap::new(2, 1).unwrap();
        pm.pixels_mut()[0] = tiny_skia::PremultipliedColorU8::from_rgba(50, 25, 0, 128).unwrap();
        pm.pixels_mut()[1] = tiny_skia::PremultipliedColorU8::from_rgba(10, 20, 30, 255).unwrap();
        assert_eq!(straight_rgba(pm), [100, 50, 0, 128, 10, 20, 30, 255]);
    }
}
