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

/// The output sequence, assembled window by window (all `(frames, features)` row-major). Each window
/// finishes the frames before its last `seed` ones; those wait to be cross-faded with the next window.
pub struct Timeline {
    seed: usize,
    window: usize,
    features: usize,
    /// The previous window's last `seed` frames, not yet final: they are cross-faded with the next.
    pending: Vec<f32>,
    pushed: usize,
}

impl Timeline {
    /// A timeline of `window`-frame windows whose first `seed` frames overlap the previous window.
    pub fn new(window: usize, seed: usize, features: usize) -> Self {
        Self { seed, window, features, pending: vec![], pushed: 0 }
    }

    /// The next window's seed: the last window's final `seed` frames (empty before the first push).
    pub fn seed(&self) -> &[f32] {
        &self.pending
    }

    /// Adds the next window and returns the frames it finished: `window − 2·seed` frames for the first
    /// (its seed frames lead in, its last `seed` wait), `window − seed` frames for every later one (its
    /// cross-faded seed frames first).
    pub fn push(&mut self, mut window: Vec<f32>) -> Vec<f32> {
        let (s, d) = (self.seed, self.features);
        let head = if self.pushed > 0 {
            align_root(&mut window, &self.pending, d);
            cross_fade(&mut window[..s * d], &self.pending, s, d);
            0
        } else {
            s * d
        };
        let tail = (self.window - s) * d;
        self.pending = window[tail..].to_vec();
        self.pushed += 1;
        window.truncate(tail);
        window.drain(..head);
        window
    }

    /// The frames still pending after the last window (its final `seed` frames).
    pub fn finish(self) -> Vec<f32> {
        self.pending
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
        let mut t = Timeline::new(6, 2, 4);
        let window = |v: f32| vec![v; 6 * 4];
        let mut out = t.push(window(1.0));
        assert_eq!(out.len(), 2 * 4, "the first window finishes the frames between its seed and its tail");
        assert_eq!(t.seed(), &[1.0; 2 * 4][..]);
        out.extend(t.push(window(4.0)));
        out.extend(t.push(window(7.0)));
        out.extend(t.finish());
        out.truncate(9 * 4);
        assert_eq!(out.len(), 9 * 4);
        // Each window's 2 seed frames fade from the previous window: 1/3 and 2/3 of the way.
        let feature3: Vec<f32> = out.chunks(4).map(|f| f[3]).collect();
        let want = [1.0, 1.0, 2.0, 3.0, 4.0, 4.0, 5.0, 6.0, 7.0];
        assert!(feature3.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5), "{feature3:?}");
        // The root (features 0..3) is shifted onto the previous window instead: no jump at all.
        assert!(out.chunks(4).all(|f| f[..3] == [1.0; 3]), "{out:?}");
    }
}
