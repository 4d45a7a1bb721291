use crate::WindowPlan;

/// `(features, frames)` feature-major (the network's layout) to `(frames, features)` row-major.
pub fn frames_major(window: &[f32], features: usize, frames: usize) -> Vec<f32> {
    let mut out = vec![0f32; window.len()];
    for d in 0..features {
        for f in 0..frames {
            out[f * features + d] = window[d * frames + f];
        }
    }
    out
}

/// The output sequence, assembled window by window (all `(frames, features)` row-major).
pub struct Timeline {
    plan: WindowPlan,
    features: usize,
    frames: Vec<f32>,
    /// The previous window's last `seed` frames, not yet written: they are cross-faded with the next.
    pending: Vec<f32>,
}

impl Timeline {
    pub fn new(plan: WindowPlan, features: usize) -> Self {
        Self {
            plan,
            features,
            frames: Vec::with_capacity(plan.windows * plan.stride * features),
            pending: vec![],
        }
    }

    /// Adds window `w` and returns the next window's seed (this window's last `seed` frames).
    pub fn push(&mut self, w: usize, mut window: Vec<f32>) -> Vec<f32> {
        let (s, d) = (self.plan.seed, self.features);
        if w > 0 {
            align_root(&mut window, &self.pending, d);
            cross_fade(&mut window[..s * d], &self.pending, s, d);
            self.frames.extend_from_slice(&window[..s * d]);
        }
        let tail = (self.plan.window - s) * d;
        self.frames.extend_from_slice(&window[s * d..tail]);
        self.pending = window[tail..].to_vec();
        self.pending.clone()
    }

    /// The whole sequence, trimmed to the plan's length.
    pub fn finish(mut self) -> Vec<f32> {
        self.frames.extend_from_slice(&self.pending);
        self.frames.truncate(self.plan.frames * self.features);
        self.frames
    }
}

/// Root continuity: shifts the root position (features 0..3) of the whole new window so that its first
/// frame sits where the previous window had that moment (the peers' alignment, normalised space).
fn align_root(window: &mut [f32], previous_tail: &[f32], features: usize) {
    let shift: Vec<f32> = (0..3).map(|k| previous_tail[k] - window[k]).collect();
    for frame in window.chunks_mut(features) {
        for k in 0..3 {
            frame[k] += shift[k];
        }
    }
}

/// Linear cross-fade over the `n` overlapping frames: frame j takes (n − j)/(n + 1) of the previous
/// window and (j + 1)/(n + 1) of the new one (the blend the peers meant, G.5).
fn cross_fade(head: &mut [f32], previous_tail: &[f32], n: usize, features: usize) {
    for j in 0..n {
        let (wp, wn) = ((n - j) as f32 / (n + 1) as f32, (j + 1) as f32 / (n + 1) as f32);
        let rows = j * features..(j + 1) * features;
        for (x, p) in head[rows.clone()].iter_mut().zip(&previous_tail[rows]) {
            *x = wp * p + wn * *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transposes_to_frames_major() {
        // 2 features × 3 frames.
        assert_eq!(
            frames_major(&[1.0, 2.0, 3.0, 10.0, 20.0, 30.0], 2, 3),
            vec![1.0, 10.0, 2.0, 20.0, 3.0, 30.0]
        );
    }

    #[test]
    fn windows_join_with_root_alignment_and_cross_fade() {
        // 6-frame windows with 2 seed frames (stride 4), 4 features; 9 output frames need 3 windows.
        let plan = WindowPlan::new(9, 6, 2).unwrap();
        let mut t = Timeline::new(plan, 4);
        let window = |v: f32| vec![v; 6 * 4];
        let seed = t.push(0, window(1.0));
        assert_eq!(seed, vec![1.0; 2 * 4]);
        t.push(1, window(4.0));
        t.push(2, window(7.0));
        let out = t.finish();
        assert_eq!(out.len(), 9 * 4);
        // Each window's 2 seed frames fade from the previous window: 1/3 and 2/3 of the way.
        let feature3: Vec<f32> = out.chunks(4).map(|f| f[3]).collect();
        let want = [1.0, 1.0, 2.0, 3.0, 4.0, 4.0, 5.0, 6.0, 7.0];
        assert!(feature3.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5), "{feature3:?}");
        // The root (features 0..3) is shifted onto the previous window instead: no jump at all.
        assert!(out.chunks(4).all(|f| f[..3] == [1.0; 3]), "{out:?}");
    }
}
