//! Transcripts made from the speech of takes that have none, when [`crate::PrepareOptions`] has a
//! transcriber (`prepare --asr-model`): each is written once to `<dataset>/transcripts/<speech>.json`
//! and used like a transcript beside the take; it is made again only when the speech is newer.

use crate::error::{Error, Result};
use crate::layout::Take;
use std::path::{Path, PathBuf};

/// The folder of the dataset that holds the transcripts made here.
pub const TRANSCRIPTS_DIR: &str = "transcripts";

/// Speech → a timed transcript file (in a format `text::read_transcript` reads).
pub trait Transcriber: Send + Sync {
    /// Writes the words of the speech `wav` to `out`, atomically.
    fn transcribe(&self, wav: &Path, out: &Path) -> std::result::Result<(), String>;
}

/// Gives each take without a transcript the one made from its speech; returns how many were made now.
pub(crate) fn fill(takes: &mut [Take], output: &Path, transcriber: &dyn Transcriber) -> Result<usize> {
    let dir = output.join(TRANSCRIPTS_DIR);
    let mut made = 0;
    for take in takes.iter_mut().filter(|t| t.transcript.is_none()) {
        let out = transcript_of(&dir, &take.wav);
        if !up_to_date(&out, &take.wav) {
            std::fs::create_dir_all(&dir).map_err(crate::error::io_at(&dir))?;
            tracing::info!("{}: no transcript; transcribing it to {}", take.wav.display(), out.display());
            transcriber
                .transcribe(&take.wav, &out)
                .map_err(|message| Error::Transcribe { path: take.wav.clone(), message })?;
            made += 1;
        }
        take.transcript = Some(out);
    }
    Ok(made)
}

fn transcript_of(dir: &Path, wav: &Path) -> PathBuf {
    let stem = wav.file_stem().map_or_else(|| "speech".into(), |s| s.to_string_lossy().into_owned());
    dir.join(format!("{stem}.json"))
}

/// Whether `made` exists and is no older than `from`.
fn up_to_date(made: &Path, from: &Path) -> bool {
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    matches!((modified(made), modified(from)), (Some(m), Some(f)) if m >= f)
}
