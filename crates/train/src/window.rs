//! Where training windows come from: the [`WindowSource`] trait (a dataset implements it) and
//! [`InMemoryWindows`], a Vec-backed source for tests and for windows already in memory.

/// The dimensions every window of a source has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowDims {
    /// Frames per window (the network's `frames`, seed frames included).
    pub frames: usize,
    /// Motion features per frame.
    pub features: usize,
    /// Audio features per frame.
    pub audio_dim: usize,
    /// Word-vector width per frame, where the source has text.
    pub text_dim: Option<usize>,
    /// Number of emotions (labels are below it).
    pub emotions: usize,
}

/// One training window, borrowed from its source.
#[derive(Debug, Clone, Copy)]
pub struct WindowRef<'a> {
    /// Normalised motion, `(frames, features)` frame-major.
    pub motion: &'a [f32],
    /// Audio features, `(frames, audio_dim)`.
    pub audio: &'a [f32],
    /// Word vectors, `(frames, text_dim)`; `None` = no transcript (a text model then sees zeros).
    pub text: Option<&'a [f32]>,
    /// Emotion label: the index into the model's emotion list.
    pub emotion: usize,
}

/// A set of equally shaped training windows.
pub trait WindowSource: Sync {
    fn dims(&self) -> WindowDims;
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Window `i < len()`.
    fn window(&self, i: usize) -> WindowRef<'_>;
}

/// Windows held in memory, one flat Vec per field.
#[derive(Debug, Clone)]
pub struct InMemoryWindows {
    dims: WindowDims,
    motion: Vec<f32>,
    audio: Vec<f32>,
    text: Vec<f32>,
    has_text: Vec<bool>,
    emotion: Vec<usize>,
}

impl InMemoryWindows {
    pub fn new(dims: WindowDims) -> Self {
        Self {
            dims,
            motion: Vec::new(),
            audio: Vec::new(),
            text: Vec::new(),
            has_text: Vec::new(),
            emotion: Vec::new(),
        }
    }

    /// Adds a window; the error names the field whose length or value does not fit the dimensions.
    pub fn push(
        &mut self,
        motion: &[f32],
        audio: &[f32],
        text: Option<&[f32]>,
        emotion: usize,
    ) -> Result<(), String> {
        let d = self.dims;
        let check = |name: &str, got: usize, width: usize| {
            if got == d.frames * width {
                Ok(())
            } else {
                Err(format!(
                    "window {}: {name} has {got} values, expected {} frames × {width}",
                    self.len(),
                    d.frames
                ))
            }
        };
        check("motion", motion.len(), d.features)?;
        check("audio", audio.len(), d.audio_dim)?;
        match (text, d.text_dim) {
            (Some(t), Some(w)) => check("text", t.len(), w)?,
            (Some(_), None) => {
                return Err(format!("window {}: text given but the source has no text_dim", self.len()))
            }
            _ => {}
        }
        if emotion >= d.emotions {
            return Err(format!("window {}: emotion {emotion} is not below {}", self.len(), d.emotions));
        }
        self.motion.extend_from_slice(motion);
        self.audio.extend_from_slice(audio);
        let text_width = d.frames * d.text_dim.unwrap_or(0);
        match text {
            Some(t) => self.text.extend_from_slice(t),
            None => self.text.resize(self.text.len() + text_width, 0.0),
        }
        self.has_text.push(text.is_some());
        self.emotion.push(emotion);
        Ok(())
    }
}

impl WindowSource for InMemoryWindows {
    fn dims(&self) -> WindowDims {
        self.dims
    }

    fn len(&self) -> usize {
        self.emotion.len()
    }

    fn window(&self, i: usize) -> WindowRef<'_> {
        let d = self.dims;
        let range = |width: usize| i * d.frames * width..(i + 1) * d.frames * width;
        WindowRef {
            motion: &self.motion[range(d.features)],
            audio: &self.audio[range(d.audio_dim)],
            text: self.has_text[i].then(|| &self.text[range(d.text_dim.unwrap_or(0))]),
            emotion: self.emotion[i],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_checks_and_window_returns_what_was_pushed() {
        let dims = WindowDims { frames: 2, features: 3, audio_dim: 1, text_dim: Some(2), emotions: 6 };
        let mut w = InMemoryWindows::new(dims);
        w.push(&[1.0; 6], &[2.0; 2], None, 1).unwrap();
        w.push(&[3.0; 6], &[4.0; 2], Some(&[5.0; 4]), 5).unwrap();
        assert!(w.push(&[1.0; 5], &[2.0; 2], None, 0).unwrap_err().contains("motion has 5 values"));
        assert!(w.push(&[1.0; 6], &[2.0; 2], None, 6).unwrap_err().contains("emotion 6"));
        assert_eq!(w.len(), 2);
        let second = w.window(1);
        assert_eq!(
            (second.motion[0], second.audio[1], second.text.unwrap()[3], second.emotion),
            (3.0, 4.0, 5.0, 5)
        );
        assert!(w.window(0).text.is_none());
    }
}
