//! The trainable parameters of [`Weights`], in a fixed order, and gradients and optimiser moments as
//! `Weights`-shaped values (same layout, including the zero row padding of the Linear weights).

use model::{EncoderLayer, LayerNorm, Linear, Weights};

/// Buffers of the state dict that are not trained (canonical names).
pub const BUFFERS: [&str; 3] =
    ["sequence_pos_encoder.pe", "embed_timestep.sequence_pos_encoder.pe", "rel_pos.inv_freq"];

/// Whether the canonical tensor `name` is trained.
pub fn is_trainable(name: &str) -> bool {
    !BUFFERS.contains(&name)
}

/// Every trainable parameter vector of `w`, in a fixed order: time MLP, style, seed, input, audio, text,
/// fuse, the encoder layers, output.
pub fn trainable(w: &mut Weights) -> Vec<&mut Vec<f32>> {
    fn linear(l: &mut Linear) -> [&mut Vec<f32>; 2] {
        [&mut l.w, &mut l.b]
    }
    fn norm(n: &mut LayerNorm) -> [&mut Vec<f32>; 2] {
        [&mut n.gamma, &mut n.beta]
    }
    let mut out = Vec::new();
    for l in [&mut w.time1, &mut w.time2, &mut w.style, &mut w.seed, &mut w.input, &mut w.audio] {
        out.extend(linear(l));
    }
    if let Some(t) = w.text.as_mut() {
        out.extend(linear(t));
    }
    out.extend(linear(&mut w.fuse));
    for EncoderLayer { in_proj, out_proj, linear1, linear2, norm1, norm2 } in w.layers.iter_mut() {
        for l in [in_proj, out_proj, linear1, linear2] {
            out.extend(linear(l));
        }
        out.extend(norm(norm1));
        out.extend(norm(norm2));
    }
    out.extend(linear(&mut w.output));
    out
}

/// Sets every trainable parameter of `w` to zero (buffers are left as they are).
pub fn zero(w: &mut Weights) {
    for p in trainable(w) {
        p.fill(0.0);
    }
}

/// A copy of `w` with every trainable parameter zero: a gradient or an optimiser moment.
pub fn zeros_like(w: &Weights) -> Weights {
    let mut z = w.clone();
    zero(&mut z);
    z
}

/// Trainable parameter count (without the row padding).
pub fn count(w: &Weights) -> usize {
    let linear = |l: &Linear| l.d_in * l.d_out + l.d_out;
    let layer = |l: &EncoderLayer| {
        [&l.in_proj, &l.out_proj, &l.linear1, &l.linear2].into_iter().map(linear).sum::<usize>()
            + 2 * (l.norm1.gamma.len() + l.norm2.gamma.len())
    };
    [&w.time1, &w.time2, &w.style, &w.seed, &w.input, &w.audio, &w.fuse, &w.output]
        .into_iter()
        .map(linear)
        .sum::<usize>()
        + w.text.as_ref().map_or(0, linear)
        + w.layers.iter().map(layer).sum::<usize>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::{ModelConfig, Variant};

    #[test]
    fn published_parameter_counts_match_the_peers() {
        // PEERS.md §A.2: 9,001,781 (DSG) and 9,021,045 (OHGesture) trainable parameters.
        let mut small = ModelConfig::published(Variant::Dsg);
        small.network.timestep_table = 1;
        assert_eq!(count(&Weights::init(small.clone(), 0)), 9_001_781);
        small.variant = Variant::Ohgesture;
        assert_eq!(count(&Weights::init(small, 0)), 9_021_045);
    }
}
