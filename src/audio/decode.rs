//! Decoding with symphonia (WAV, FLAC, MP3, Ogg Vorbis; any rate, any channel count), mixed to mono f32 packet by
//! packet: the caller receives each packet's mono samples as they are decoded, so no copy of the song is held here.

use std::io::{Read, Seek, SeekFrom};
use std::panic::{AssertUnwindSafe, catch_unwind};

use symphonia::core::audio::{AudioBuffer, AudioBufferRef, Signal};
use symphonia::core::codecs::{CODEC_TYPE_NULL, DecoderOptions};
use symphonia::core::conv::IntoSample;
use symphonia::core::errors::Error as SymphoniaError;
use symphonia::core::formats::FormatOptions;
use symphonia::core::io::{MediaSource, MediaSourceStream};
use symphonia::core::meta::MetadataOptions;
use symphonia::core::probe::Hint;
use symphonia::core::sample::Sample;

use super::{AudioError, MAX_SAMPLE_RATE, MIN_SAMPLE_RATE};

/// What the decoder found, once the stream is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeInfo {
    /// Sample rate in Hz.
    pub sample_rate: u32,
    /// Channels of the source (mixed to one).
    pub channels: u16,
    /// Sample frames decoded (per channel).
    pub frames: u64,
}

/// Rejects sample rates outside 8-192 kHz.
pub fn check_rate(rate: u32) -> Result<(), AudioError> {
    if (MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&rate) {
        Ok(())
    } else {
        Err(AudioError::SampleRate(rate))
    }
}

/// A `Read + Seek` value as a symphonia media source (symphonia only implements it for files and cursors).
struct Source<R> {
    inner: R,
    len: Option<u64>,
}

impl<R: Read> Read for Source<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.inner.read(buf)
    }
}

impl<R: Seek> Seek for Source<R> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

impl<R: Read + Seek + Send + Sync> MediaSource for Source<R> {
    fn is_seekable(&self) -> bool {
        true
    }
    fn byte_len(&self) -> Option<u64> {
        self.len
    }
}

/// Decodes the first audio track of `source`, calling `on_block(sample_rate, mono)` with each packet's samples
/// mixed to mono (the mean of the channels, so a mono file and its copy in every channel give the same signal).
///
/// A damaged packet is skipped, as symphonia recommends; a stream that ends early (a truncated file) ends the
/// signal there. Only a stream of which nothing decodes is an error.
pub fn decode<R, F>(mut source: R, extension: Option<&str>, mut on_block: F) -> Result<DecodeInfo, AudioError>
where
    R: Read + Seek + Send + Sync + 'static,
    F: FnMut(u32, &[f32]),
{
    let len = source.seek(SeekFrom::End(0))?;
    source.seek(SeekFrom::Start(0))?;
    if len == 0 {
        return Err(AudioError::Empty);
    }
    check_flac_comments(&mut source)?;
    source.seek(SeekFrom::Start(0))?;
    check_wav_rate(&mut source)?;
    source.seek(SeekFrom::Start(0))?;
    let stream = MediaSourceStream::new(
        Box::new(Source {
            inner: source,
            len: Some(len),
        }),
        Default::default(),
    );
    // Symphonia is written to return errors on bad data, but its decoders are large; a panic inside one on a
    // hostile file must still come out as an error, never as a crash of the caller.
    catch_unwind(AssertUnwindSafe(|| decode_stream(stream, extension, &mut on_block))).unwrap_or_else(|_| {
        Err(AudioError::Decode(
            "the decoder failed on this data (internal decoder error)".into(),
        ))
    })
}

/// Checks the Vorbis comment block of a FLAC file before symphonia reads it. Symphonia sizes each comment's buffer
/// from its length field before checking it against the block, so a damaged length of up to 4 GiB becomes an
/// allocation that large (found by the fuzzer); a comment that claims more bytes than its block holds is an error
/// here instead. Files that are not FLAC are left alone.
fn check_flac_comments<R: Read + Seek>(source: &mut R) -> Result<(), AudioError> {
    let mut magic = [0u8; 4];
    if source.read_exact(&mut magic).is_err() || &magic != b"fLaC" {
        return Ok(());
    }
    let damaged = |what: String| AudioError::Decode(format!("FLAC metadata is damaged: {what}"));
    loop {
        let mut header = [0u8; 4];
        if source.read_exact(&mut header).is_err() {
            return Ok(()); // Truncated: symphonia reports what it can.
        }
        let (last, kind) = (header[0] & 0x80 != 0, header[0] & 0x7f);
        let block_len = u32::from_be_bytes([0, header[1], header[2], header[3]]) as u64;
        if kind == 4 {
            // VORBIS_COMMENT: vendor length and string, comment count, then length-prefixed comments, all
            // little-endian u32 lengths (Vorbis I spec, section 5).
            let mut left = block_len;
            let take_u32 = |source: &mut R, left: &mut u64| -> Result<Option<u64>, AudioError> {
                if *left < 4 {
                    return Ok(None);
                }
                let mut b = [0u8; 4];
                source.read_exact(&mut b)?;
                *left -= 4;
                Ok(Some(u32::from_le_bytes(b) as u64))
            };
            let Some(vendor) = take_u32(source, &mut left)? else {
                return Err(damaged("the comment block is too short".into()));
            };
            if vendor > left {
                return Err(damaged(format!(
                    "the vendor string claims {vendor} bytes, the block holds {left}"
                )));
            }
            source.seek(SeekFrom::Current(vendor as i64))?;
            left -= vendor;
            let Some(count) = take_u32(source, &mut left)? else {
                return Err(damaged("the comment block has no comment count".into()));
            };
            for k in 0..count {
                let Some(n) = take_u32(source, &mut left)? else {
                    return Err(damaged(format!("comment {k} of {count} is missing")));
                };
                if n > left {
                    return Err(damaged(format!("comment {k} claims {n} bytes, the block holds {left}")));
                }
                source.seek(SeekFrom::Current(n as i64))?;
                left -= n;
            }
            return Ok(());
        }
        source.seek(SeekFrom::Current(block_len as i64))?;
        if last {
            return Ok(());
        }
    }
}

/// Checks a WAV file's sample rate before symphonia reads it: its WAV reader builds the track's time base from the
/// `fmt ` chunk's rate, and a rate of 0 panics there (caught, but its message would reach the user's terminal).
/// Files that are not RIFF WAVE, or have no `fmt ` chunk, are left to symphonia.
fn check_wav_rate<R: Read + Seek>(source: &mut R) -> Result<(), AudioError> {
    let mut riff = [0u8; 12];
    if source.read_exact(&mut riff).is_err() || &riff[0..4] != b"RIFF" || &riff[8..12] != b"WAVE" {
        return Ok(());
    }
    // Chunks: a 4-byte id, a little-endian u32 length, the data padded to an even length (RIFF, Microsoft 1991).
    loop {
        let mut header = [0u8; 8];
        if source.read_exact(&mut header).is_err() {
            return Ok(());
        }
        let len = u32::from_le_bytes([header[4], header[5], header[6], header[7]]) as i64;
        if &header[0..4] == b"fmt " {
            // WAVEFORMATEX: format tag (2 bytes), channels (2), then the sample rate (4).
            let mut fmt = [0u8; 8];
            if source.read_exact(&mut fmt).is_err() {
                return Ok(());
            }
            if u32::from_le_bytes([fmt[4], fmt[5], fmt[6], fmt[7]]) == 0 {
                return Err(AudioError::Decode("the WAV header gives a sample rate of 0".into()));
            }
            return Ok(());
        }
        source.seek(SeekFrom::Current(len + (len & 1)))?;
    }
}

fn decode_stream<F>(
    stream: MediaSourceStream,
    extension: Option<&str>,
    on_block: &mut F,
) -> Result<DecodeInfo, AudioError>
where
    F: FnMut(u32, &[f32]),
{
    let mut hint = Hint::new();
    if let Some(ext) = extension {
        hint.with_extension(ext);
    }
    // Gapless trimming removes MP3/Vorbis encoder delay and padding, which would otherwise shift every onset.
    let format_options = FormatOptions {
        enable_gapless: true,
        ..FormatOptions::default()
    };
    let probed = symphonia::default::get_probe()
        .format(&hint, stream, &format_options, &MetadataOptions::default())
        .map_err(|e| {
            AudioError::Unsupported(match e {
                // The probe read to the end without finding a header it knows.
                SymphoniaError::IoError(_) => "no WAV, FLAC, MP3 or Ogg header found in its bytes".into(),
                other => other.to_string(),
            })
        })?;
    let mut format = probed.format;
    let track = format
        .tracks()
        .iter()
        .find(|t| t.codec_params.codec != CODEC_TYPE_NULL)
        .ok_or_else(|| AudioError::NoTrack("the container has no audio track".into()))?;
    let track_id = track.id;
    if let Some(rate) = track.codec_params.sample_rate {
        check_rate(rate)?;
    }
    // A well-formed file with no samples (a WAV with an empty data chunk) is an empty signal, not an error.
    let empty = track.codec_params.sample_rate.map(|rate| DecodeInfo {
        sample_rate: rate,
        channels: track.codec_params.channels.map_or(1, |c| c.count().max(1) as u16),
        frames: 0,
    });
    let mut decoder = symphonia::default::get_codecs()
        .make(&track.codec_params, &DecoderOptions::default())
        .map_err(|e| AudioError::NoTrack(e.to_string()))?;

    let mut info: Option<DecodeInfo> = None;
    let mut mono = Vec::new();
    let mut last_error: Option<String> = None;
    loop {
        let packet = match format.next_packet() {
            Ok(p) => p,
            // The normal end of a stream, and the end of a truncated one.
            Err(SymphoniaError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            // A new chained stream: one analysis covers the first.
            Err(SymphoniaError::ResetRequired) => break,
            Err(e) => {
                // The demuxer cannot go on; what was decoded so far is the signal.
                last_error = Some(e.to_string());
                break;
            }
        };
        if packet.track_id() != track_id {
            continue;
        }
        let decoded = match decoder.decode(&packet) {
            Ok(d) => d,
            Err(SymphoniaError::DecodeError(e)) => {
                last_error = Some(e.to_string());
                continue;
            }
            Err(SymphoniaError::IoError(e)) => {
                last_error = Some(e.to_string());
                continue;
            }
            Err(e) => return Err(AudioError::Decode(e.to_string())),
        };
        let spec = *decoded.spec();
        let channels = spec.channels.count();
        if channels == 0 {
            return Err(AudioError::Decode("a packet has no channels".into()));
        }
        let info = match &mut info {
            Some(i) => {
                if i.sample_rate != spec.rate {
                    return Err(AudioError::SampleRateChange(i.sample_rate, spec.rate));
                }
                i
            }
            None => {
                check_rate(spec.rate)?;
                info.insert(DecodeInfo {
                    sample_rate: spec.rate,
                    channels: channels as u16,
                    frames: 0,
                })
            }
        };
        mix_to_mono(&decoded, &mut mono);
        if let Some(i) = super::first_non_finite(&mono) {
            return Err(AudioError::NonFinite(info.frames + i as u64));
        }
        info.frames += mono.len() as u64;
        if !mono.is_empty() {
            on_block(info.sample_rate, &mono);
        }
    }
    match (info, last_error, empty) {
        (Some(i), _, _) => Ok(i),
        (None, None, Some(empty)) => Ok(empty),
        (None, error, _) => Err(AudioError::Decode(
            error.unwrap_or_else(|| "the stream holds no audio samples".into()),
        )),
    }
}

/// Mixes one decoded packet to mono in `out` (replacing its contents).
fn mix_to_mono(decoded: &AudioBufferRef<'_>, out: &mut Vec<f32>) {
    match decoded {
        AudioBufferRef::U8(b) => mix(b, out),
        AudioBufferRef::U16(b) => mix(b, out),
        AudioBufferRef::U24(b) => mix(b, out),
        AudioBufferRef::U32(b) => mix(b, out),
        AudioBufferRef::S8(b) => mix(b, out),
        AudioBufferRef::S16(b) => mix(b, out),
        AudioBufferRef::S24(b) => mix(b, out),
        AudioBufferRef::S32(b) => mix(b, out),
        AudioBufferRef::F32(b) => mix(b, out),
        AudioBufferRef::F64(b) => mix(b, out),
    }
}

fn mix<S: Sample + IntoSample<f32>>(buf: &AudioBuffer<S>, out: &mut Vec<f32>) {
    let channels = buf.spec().channels.count();
    out.clear();
    out.extend(buf.chan(0).iter().map(|&s| s.into_sample()));
    for c in 1..channels {
        for (o, &s) in out.iter_mut().zip(buf.chan(c)) {
            *o += IntoSample::<f32>::into_sample(s);
        }
    }
    if channels > 1 {
        let scale = 1.0 / channels as f32;
        for o in out.iter_mut() {
            *o *= scale;
        }
    }
}

#[cfg(test)]
mod flac_comment_tests {
    use super::*;

    #[test]
    fn a_flac_comment_longer_than_its_block_is_an_error_not_an_allocation() {
        // fLaC, then a last VORBIS_COMMENT block of 12 bytes: vendor length 0, one comment claiming 4 GiB.
        let mut bytes = b"fLaC".to_vec();
        bytes.extend_from_slice(&[0x84, 0, 0, 12]);
        bytes.extend_from_slice(&0u32.to_le_bytes());
        bytes.extend_from_slice(&1u32.to_le_bytes());
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let err = decode(std::io::Cursor::new(bytes), Some("flac"), |_, _| {}).unwrap_err();
        assert!(err.to_string().contains("comment 0 claims 4294967295 bytes"), "{err}");
    }
}
