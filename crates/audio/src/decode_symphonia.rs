//! Non-WAV containers (FLAC) through symphonia.

use crate::decoded::{Decoded, DurationLimit};
use crate::{Error, Result};
use std::panic::AssertUnwindSafe;
use std::path::Path;
use symphonia::core::codecs::audio::AudioDecoderOptions;
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::probe::Hint;
use symphonia::core::formats::{FormatOptions, TrackType};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;

/// Decodes the default audio track of `path` to interleaved f32.
///
/// symphonia's demuxers do unchecked arithmetic on header fields (0.6.1's WAVE reader multiplies a
/// `fmt ` chunk's channel count by its sample width in a u16), which panics where overflow checks
/// are on; a hostile file must be an error naming it, not a dead service or batch run.
pub(crate) fn decode_other(path: &Path, limit: &DurationLimit) -> Result<Decoded> {
    std::panic::catch_unwind(AssertUnwindSafe(|| decode_unguarded(path, limit))).unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("a panic");
        Err(Error::Corrupt { path: path.to_owned(), what: format!("the decoder failed on it ({why})") })
    })
}

fn decode_unguarded(path: &Path, limit: &DurationLimit) -> Result<Decoded> {
    let file = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
    let mss = MediaSourceStream::new(Box::new(file), Default::default());
    let mut hint = Hint::new();
    if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
        hint.with_extension(ext);
    }
    let mut format = symphonia::default::get_probe()
        .probe(&hint, mss, FormatOptions::default(), MetadataOptions::default())
        .map_err(|e| match e {
            SymError::Unsupported(_) => Error::Unsupported {
                path: path.to_owned(),
                what: "not a WAV or FLAC file (or a codec that is not built in)".into(),
            },
            other => sym_error(path, other),
        })?;
    let track = format
        .default_track(TrackType::Audio)
        .ok_or_else(|| Error::Unsupported { path: path.to_owned(), what: "no audio track".into() })?;
    let track_id = track.id;
    let params = track
        .codec_params
        .as_ref()
        .and_then(|p| p.audio())
        .ok_or_else(|| Error::Unsupported {
            path: path.to_owned(),
            what: "no audio codec parameters".into(),
        })?
        .clone();
    if let (Some(frames), Some(rate)) = (track.num_frames, params.sample_rate) {
        limit.check(frames, rate)?;
    }
    let mut decoder = symphonia::default::get_codecs()
        .make_audio_decoder(&params, &AudioDecoderOptions::default())
        .map_err(|e| sym_error(path, e))?;

    let mut interleaved: Vec<f32> = Vec::new();
    let mut packet_samples: Vec<f32> = Vec::new();
    let mut channels = params.channels.as_ref().map_or(0, |c| c.count());
    let mut rate = params.sample_rate.unwrap_or(0);
    while let Some(packet) = format.next_packet().map_err(|e| sym_error(path, e))? {
        if packet.track_id != track_id {
            continue;
        }
        let buf = decoder.decode(&packet).map_err(|e| sym_error(path, e))?;
        channels = buf.spec().channels().count();
        rate = buf.spec().rate();
        packet_samples.resize(buf.samples_interleaved(), 0.0);
        buf.copy_to_slice_interleaved(&mut packet_samples);
        interleaved.extend_from_slice(&packet_samples);
        limit.check((interleaved.len() / channels.max(1)) as u64, rate)?;
    }
    if channels == 0 || rate == 0 {
        return Err(Error::Corrupt {
            path: path.to_owned(),
            what: format!("{channels} channels at {rate} Hz"),
        });
    }
    Ok(Decoded { interleaved, channels, sample_rate_hz: rate })
}

fn sym_error(path: &Path, e: SymError) -> Error {
    let path = path.to_owned();
    match e {
        SymError::IoError(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::Corrupt { path, what: "the stream ends early (truncated file)".into() }
        }
        SymError::IoError(source) => Error::Io { path, source },
        SymError::Unsupported(what) => Error::Unsupported { path, what: what.into() },
        other => Error::Corrupt { path, what: other.to_string() },
    }
}
