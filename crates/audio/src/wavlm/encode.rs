//! Whole files through WavLM window by window (bounded memory), with the peers' conventions.
//!
//! * Motion rate (DSG `sample.py`, PEERS.md §C.4/D.1): 20 fps, `n = len·20 // 16000` frames. Chunk i
//!   holds 64 000 new samples (4 s) preceded by 6 400 samples of context (the previous chunk's last
//!   samples, zeros for the first): 70 400 samples → 219 WavLM frames → linear interpolation
//!   (align_corners) to 88 frames; the first 8 (the context) are dropped, leaving 80 frames, so frame j
//!   is time j/20 s. The last chunk is zero-padded and the result trimmed to n frames.
//! * Native (50 Hz for WavLM-Large): `config.n_frames(len)` frames, frame f covering samples
//!   [320 f, 320 f + 400). Files of up to 500 frames (10 s) are one pass, exactly as HF's
//!   `WavLMModel` on the whole waveform; longer ones go in windows of 500 frames with 50 frames (1 s) of
//!   real context on each side where the file has it (never zero padding).

use super::WavLm;
use crate::{Error, Mat, Result};

/// Samples per window at 16 kHz (88 frames at 20 fps).
pub const WINDOW_SAMPLES: usize = 70_400;
/// New samples per window (80 frames at 20 fps).
pub const NEW_SAMPLES: usize = 64_000;
/// Context samples before the new ones (8 frames at 20 fps).
pub const CONTEXT_SAMPLES: usize = WINDOW_SAMPLES - NEW_SAMPLES;
/// Frames per window at the motion rate, and the context frames dropped from each.
pub const WINDOW_FRAMES: usize = 88;
pub const CONTEXT_FRAMES: usize = 8;
/// Native windows: new frames per window, and context frames on each side.
pub const NATIVE_WINDOW_FRAMES: usize = 500;
pub const NATIVE_CONTEXT_FRAMES: usize = 50;

/// Which representation to return.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// The last layer after the final layer norm (the peers' choice).
    Last,
    /// HF `hidden_states[k]`: 0 is the input of layer 0, k the output of layer k (no final norm).
    Hidden(usize),
}

/// Progress callback: (windows done, windows in all).
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize);

impl WavLm {
    /// One window's features for `layer`.
    pub fn features(&self, samples: &[f32], layer: Layer) -> Result<Mat> {
        match layer {
            Layer::Last => Ok(self.forward(samples, false)?.last_hidden_state),
            Layer::Hidden(k) => {
                let layers = self.config().num_hidden_layers;
                if k > layers {
                    return Err(Error::InvalidSetting {
                        name: "layer",
                        value: k.to_string(),
                        expected: format!("a hidden state of this WavLM, 0 to {layers}"),
                    });
                }
                Ok(self.forward(samples, true)?.hidden_states.swap_remove(k))
            }
        }
    }

    /// Features at 20 fps for a 16 kHz signal: (`len·20 // 16000` × hidden).
    pub fn encode_motion_rate(&self, samples: &[f32], layer: Layer, progress: Progress) -> Result<Mat> {
        let n_frames = samples.len() * 20 / 16_000;
        let windows = n_frames.div_ceil(WINDOW_FRAMES - CONTEXT_FRAMES);
        let hidden = self.config().hidden_size;
        let mut out = Mat { rows: 0, cols: hidden, data: Vec::with_capacity(n_frames * hidden) };
        for i in 0..windows {
            let frames = self.motion_rate_chunk(samples, 0, i, layer)?;
            out.data.extend_from_slice(&frames.data);
            out.rows += frames.rows;
            progress(i + 1, windows);
        }
        truncate_rows(&mut out, n_frames);
        Ok(out)
    }

    /// Chunk `i` of [`WavLm::encode_motion_rate`]: its 80 frames (times `4i` s to `4(i + 1)` s), from
    /// samples `[64 000 i − 6 400, 64 000 (i + 1))` of a signal of which `part` holds the samples from
    /// `offset` on (zeros before the signal and past `part`'s end, as past the signal's). Each chunk
    /// depends on those samples only, so a stream encodes each once and gets the whole file's frames.
    /// Errors when `part` starts after the chunk's first sample.
    pub fn motion_rate_chunk(&self, part: &[f32], offset: usize, i: usize, layer: Layer) -> Result<Mat> {
        let start = (i * NEW_SAMPLES) as isize - CONTEXT_SAMPLES as isize;
        if (start.max(0) as usize) < offset {
            return Err(Error::Input {
                what: format!("WavLM chunk {i} reads from sample {start}, the part starts at {offset}"),
            });
        }
        let window = padded_slice(part, start - offset as isize, WINDOW_SAMPLES);
        let frames = interpolate_align_corners(&self.features(&window, layer)?, WINDOW_FRAMES);
        let hidden = frames.cols;
        Ok(Mat {
            rows: WINDOW_FRAMES - CONTEXT_FRAMES,
            cols: hidden,
            data: frames.data[CONTEXT_FRAMES * hidden..].to_vec(),
        })
    }

    /// Features at the model's own rate (50 Hz): (`config.n_frames(len)` × hidden).
    pub fn encode_native(&self, samples: &[f32], layer: Layer, progress: Progress) -> Result<Mat> {
        let c = self.config();
        let (hop, field) = (c.hop_samples(), c.receptive_field());
        let n_frames = c.n_frames(samples.len());
        let windows = n_frames.div_ceil(NATIVE_WINDOW_FRAMES);
        let mut out =
            Mat { rows: 0, cols: c.hidden_size, data: Vec::with_capacity(n_frames * c.hidden_size) };
        for i in 0..windows {
            let (first, end) = (i * NATIVE_WINDOW_FRAMES, ((i + 1) * NATIVE_WINDOW_FRAMES).min(n_frames));
            let (ctx_first, ctx_end) =
                (first.saturating_sub(NATIVE_CONTEXT_FRAMES), (end + NATIVE_CONTEXT_FRAMES).min(n_frames));
            let span =
                samples.get(ctx_first * hop..(ctx_end - 1) * hop + field).ok_or_else(|| Error::Input {
                    what: format!(
                        "WavLM window of frames {ctx_first}..{ctx_end} runs past {} samples",
                        samples.len()
                    ),
                })?;
            let feats = self.features(span, layer)?;
            if feats.rows != ctx_end - ctx_first {
                return Err(Error::Input {
                    what: format!(
                        "WavLM window gave {} frames, expected {} (conv strides vs. hop)",
                        feats.rows,
                        ctx_end - ctx_first
                    ),
                });
            }
            out.data
                .extend_from_slice(&feats.data[(first - ctx_first) * out.cols..(end - ctx_first) * out.cols]);
            out.rows += end - first;
            progress(i + 1, windows);
        }
        Ok(out)
    }
}

fn truncate_rows(m: &mut Mat, rows: usize) {
    m.rows = m.rows.min(rows);
    m.data.truncate(m.rows * m.cols);
}

/// `len` samples from `start` (may be negative or run past the end: zeros there).
fn padded_slice(samples: &[f32], start: isize, len: usize) -> Vec<f32> {
    (0..len)
        .map(|i| {
            let idx = start + i as isize;
            if idx >= 0 && (idx as usize) < samples.len() {
                samples[idx as usize]
            } else {
                0.0
            }
        })
        .collect()
}

/// `F.interpolate(x.T, size=out_rows, mode='linear', align_corners=True).T` on (T × C) rows, in f32
/// as PyTorch computes it: source position `j·(T−1)/(out−1)`.
pub fn interpolate_align_corners(x: &Mat, out_rows: usize) -> Mat {
    let mut y = Mat::zeros(out_rows, x.cols);
    if x.rows == 0 {
        return y;
    }
    let scale = if out_rows > 1 { (x.rows - 1) as f32 / (out_rows - 1) as f32 } else { 0.0 };
    for j in 0..out_rows {
        let src = scale * j as f32;
        let i0 = (src as usize).min(x.rows - 1);
        let i1 = (i0 + 1).min(x.rows - 1);
        let w1 = src - i0 as f32;
        let w0 = 1.0 - w1;
        let (a, b) = (x.row(i0), x.row(i1));
        for (c, dst) in y.data[j * x.cols..(j + 1) * x.cols].iter_mut().enumerate() {
            *dst = w0 * a[c] + w1 * b[c];
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_keeps_the_ends_and_is_linear() {
        let x = Mat { rows: 3, cols: 1, data: vec![0.0, 10.0, 30.0] };
        let y = interpolate_align_corners(&x, 5);
        assert_eq!(y.data, vec![0.0, 5.0, 10.0, 20.0, 30.0]);
        let single = interpolate_align_corners(&x, 1);
        assert_eq!(single.data, vec![0.0]);
    }

    #[test]
    fn padded_slices_are_zero_outside() {
        assert_eq!(padded_slice(&[1.0, 2.0], -1, 4), vec![0.0, 1.0, 2.0, 0.0]);
    }
}
