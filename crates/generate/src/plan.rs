use crate::{input_error, Conditions, Error};

/// How a sequence of `frames` motion frames is cut into overlapping windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowPlan {
    /// Output length in motion frames.
    pub frames: usize,
    /// Frames per window (88 published).
    pub window: usize,
    /// Seed frames at the start of each window, overlapping the previous one (8 published).
    pub seed: usize,
    /// New frames per window: `window − seed`.
    pub stride: usize,
    /// Number of windows: ⌈frames / stride⌉.
    pub windows: usize,
}

impl WindowPlan {
    pub fn new(frames: usize, window: usize, seed: usize) -> Result<Self, Error> {
        if frames == 0 {
            return Err(input_error("audio", "no frames to generate".into()));
        }
        if seed >= window {
            return Err(input_error(
                "seed",
                format!("{seed} seed frames do not fit a {window}-frame window"),
            ));
        }
        let stride = window - seed;
        Ok(Self { frames, window, seed, stride, windows: frames.div_ceil(stride) })
    }

    /// Timeline frame of window `w`'s first frame (negative for the first window's seed frames).
    pub fn start(&self, w: usize) -> isize {
        (w * self.stride) as isize - self.seed as isize
    }

    /// Window `w` of per-frame features `(frames, dim)`: `(window, dim)`, frames outside the input
    /// repeating the nearest edge frame (the features of silence are unknown without the waveform).
    pub fn slice_frames(&self, data: &[f32], dim: usize, w: usize) -> Vec<f32> {
        let last = self.frames as isize - 1;
        (0..self.window as isize)
            .flat_map(|k| {
                let f = (self.start(w) + k).clamp(0, last) as usize;
                data[f * dim..(f + 1) * dim].iter().copied()
            })
            .collect()
    }

    /// Window `w` of the word vectors, zeros (silence) outside the transcript; `None` for models
    /// without text. A text model given no transcript hears silence throughout.
    pub fn text(&self, cond: &Conditions<'_>, config: &model::ModelConfig, w: usize) -> Option<Vec<f32>> {
        if !config.variant.has_text() {
            return None;
        }
        let dim = config.text.dim;
        let mut out = vec![0f32; self.window * dim];
        if let Some(text) = cond.text {
            for k in 0..self.window {
                let f = self.start(w) + k as isize;
                if (0..self.frames as isize).contains(&f) {
                    let f = f as usize;
                    out[k * dim..(k + 1) * dim].copy_from_slice(&text[f * dim..(f + 1) * dim]);
                }
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_counts_cover_any_length() {
        for (frames, windows) in [(1, 1), (10, 1), (78, 1), (80, 1), (81, 2), (160, 2), (1220, 16)] {
            let plan = WindowPlan::new(frames, 88, 8).unwrap();
            assert_eq!(plan.windows, windows, "{frames} frames");
            assert!(plan.windows * plan.stride >= frames);
        }
        assert!(WindowPlan::new(0, 88, 8).is_err());
        assert!(WindowPlan::new(10, 8, 8).is_err());
    }

    #[test]
    fn slices_line_up_with_the_timeline_and_repeat_edges() {
        let plan = WindowPlan::new(100, 88, 8).unwrap();
        let data: Vec<f32> = (0..100).map(|f| f as f32).collect();
        let w0 = plan.slice_frames(&data, 1, 0);
        assert_eq!(&w0[..9], &[0.0; 9], "8 lead-in frames repeat frame 0");
        assert_eq!(w0[87], 79.0);
        let w1 = plan.slice_frames(&data, 1, 1);
        assert_eq!(w1[0], 72.0, "window 1 starts 8 frames before frame 80");
        assert_eq!(w1[27], 99.0);
        assert_eq!(w1[87], 99.0, "past the end repeats the last frame");
    }
}
