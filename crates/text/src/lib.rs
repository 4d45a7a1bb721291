//! Text features for OHGesture: the words of the speech, aligned in time, as word vectors per motion
//! frame (PEERS.md §C.5).
//!
//! * [`read_transcript`]: Praat TextGrid (long/short, UTF-8/UTF-16, any line end), MFA CSV, `start end
//!   word` lists, Gentle / Whisper / WhisperX JSON, SRT, WebVTT and plain `.lab` text, into
//!   time-sorted [`Word`]s (empty labels are silence and dropped; disorder is sorted and counted).
//! * [`normalise`]: the peers' word normalisation (contractions expanded, punctuation stripped, lower
//!   case).
//! * [`Vectors`]: fastText `.vec`/`.bin`, word2vec text/binary and GloVe text, indexed once into a
//!   memory-mapped cache beside the file; fastText subword vectors for out-of-vocabulary words,
//!   computed as gensim does.
//! * [`align`]: word vectors per frame, `frames int(start·fps) .. int(end·fps)`, as OHGesture's
//!   `word2vec.py` builds them.

mod align;
mod decode;
mod error;
mod formats;
mod normalise;
pub mod vectors;
mod words;

pub use align::{align, AlignOptions, Aligned, Lookup, Oov};
pub use decode::decode;
pub use error::{Error, ParseError, Result};
pub use formats::{parse_transcript, read_transcript, textgrid, write, Format, ReadOptions};
pub use normalise::normalise;
pub use vectors::{CachePolicy, VectorFormat, Vectors};
pub use words::{spread, Transcript, Word};
