//! New weights for training ([`Weights::init`], PyTorch's default initialisation) and weights back to a
//! state dict ([`Weights::to_tensors`], canonical names, PyTorch `[out, in]` layout).

use crate::checkpoint::keys;
use crate::weights::Linear;
use crate::{ModelConfig, Tensor, TensorMap, Weights};
use splitmix::SplitMix64;

/// The stream of tensor `name` under `seed` (one per tensor, so that the values of one tensor do not
/// depend on the shapes of the others).
fn tensor_stream(seed: u64, name: &str) -> SplitMix64 {
    // FNV-1a of the name, mixed with the seed.
    let hash =
        name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    SplitMix64::new(hash ^ seed.wrapping_mul(splitmix::GAMMA))
}

/// `n` values uniform in [−bound, bound).
fn uniform(rng: &mut SplitMix64, n: usize, bound: f32) -> Vec<f32> {
    (0..n).map(|_| rng.symmetric_f32(bound)).collect()
}

/// The sinusoidal timestep table of PEERS.md §A.3 (`PositionalEncoding.pe`), `[rows, width]`, in f32 as
/// PyTorch computes it: `pe[p, 2i] = sin(p·exp(2i·(−ln 10000 / width)))`, `pe[p, 2i+1] = cos(…)`.
pub fn timestep_table(rows: usize, width: usize) -> Vec<f32> {
    let scale = (-(10000f64.ln()) / width as f64) as f32;
    let div: Vec<f32> = (0..width.div_ceil(2)).map(|i| ((2 * i) as f32 * scale).exp()).collect();
    let mut pe = vec![0.0f32; rows * width];
    for (p, row) in pe.chunks_exact_mut(width).enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            let angle = p as f32 * div[c / 2];
            *v = if c % 2 == 0 { angle.sin() } else { angle.cos() };
        }
    }
    pe
}

/// The rotary inverse frequencies of PEERS.md §A.6 for heads of width `head`:
/// `1 / 10000^(2j / head)`, j < head / 2, in f32.
pub fn rotary_inv_freq(head: usize) -> Vec<f32> {
    (0..head / 2).map(|j| 1.0 / 10000f32.powf((2 * j) as f32 / head as f32)).collect()
}

/// `[out, in]` PyTorch layout of a Linear weight.
fn linear_to_torch(l: &Linear) -> (Tensor, Tensor) {
    let mut weight = vec![0.0; l.d_out * l.d_in];
    for (o, row) in weight.chunks_exact_mut(l.d_in).enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            *v = l.w[i * l.ld + o];
        }
    }
    (Tensor::new(vec![l.d_out, l.d_in], weight), Tensor::new(vec![l.d_out], l.b.clone()))
}

/// The initial value of tensor `name` of shape `shape` (`fan_in` = the input width of its Linear).
fn initial(seed: u64, name: &str, shape: &[usize], fan_in: usize, config: &ModelConfig) -> Vec<f32> {
    let n = &config.network;
    let count = shape.iter().product();
    let mut rng = tensor_stream(seed, name);
    if name.ends_with("sequence_pos_encoder.pe") {
        timestep_table(shape[0], shape[2])
    } else if name == "rel_pos.inv_freq" {
        rotary_inv_freq(n.latent / n.local_heads)
    } else if name.ends_with("in_proj_weight") {
        // MultiheadAttention._reset_parameters: Xavier-uniform over [3d, d].
        uniform(&mut rng, count, (6.0 / (shape[0] + shape[1]) as f32).sqrt())
    } else if name.ends_with("in_proj_bias") || name.ends_with("out_proj.bias") {
        vec![0.0; count]
    } else if name.contains(".norm") {
        vec![if name.ends_with(".weight") { 1.0 } else { 0.0 }; count]
    } else {
        uniform(&mut rng, count, 1.0 / (fan_in as f32).sqrt())
    }
}

impl Weights {
    /// Fresh weights for `config` with PyTorch's default initialisation: `nn.Linear` weight and bias
    /// U(−1/√in, 1/√in); `MultiheadAttention`'s `in_proj_weight` Xavier-uniform, `in_proj_bias` and
    /// `out_proj.bias` zero; LayerNorm γ = 1, β = 0; the timestep table and rotary frequencies as the peers
    /// compute them. The same `seed` gives the same weights; every tensor has its own random stream.
    pub fn init(config: ModelConfig, seed: u64) -> Weights {
        let expected = keys::expected(&config);
        let fan_in = |name: &str| {
            let weight = name.strip_suffix("bias").map(|stem| format!("{stem}weight"));
            let key = weight.as_deref().unwrap_or(name);
            expected.iter().find(|(k, _)| k == key).map_or(1, |(_, s)| *s.last().unwrap())
        };
        let map: TensorMap = expected
            .iter()
            .map(|(name, shape)| {
                let data = initial(seed, name, shape, fan_in(name), &config);
                (name.clone(), Tensor::new(shape.clone(), data))
            })
            .collect();
        Weights::from_tensors(map, config, "Weights::init").expect("init builds exactly the expected tensors")
    }

    /// Every tensor in canonical names and PyTorch layout, exactly what [`Weights::from_tensors`] takes
    /// (the timestep table under both of its peer names, `[rows, 1, latent]`).
    pub fn to_tensors(&self) -> TensorMap {
        let n = &self.config.network;
        let mut map = TensorMap::new();
        let linear = |map: &mut TensorMap, name: &str, l: &Linear, weight_key: &str, bias_key: &str| {
            let (w, b) = linear_to_torch(l);
            map.insert(format!("{name}{weight_key}"), w);
            map.insert(format!("{name}{bias_key}"), b);
        };
        let plain = [
            ("speech_linear_encoder.audio_feature_map", &self.audio),
            ("embed_timestep.time_embed.0", &self.time1),
            ("embed_timestep.time_embed.2", &self.time2),
            ("style_linear_encoder", &self.style),
            ("seed_gesture_linear", &self.seed),
            ("input_process.poseEmbedding", &self.input),
            ("input_process2", &self.fuse),
            ("output_process.poseFinal", &self.output),
        ];
        for (name, l) in plain {
            linear(&mut map, name, l, ".weight", ".bias");
        }
        if let Some(text) = &self.text {
            linear(&mut map, "text_linear_encoder.text_feature_map", text, ".weight", ".bias");
        }
        for (i, layer) in self.layers.iter().enumerate() {
            let p = format!("seqTransEncoder.layers.{i}");
            linear(&mut map, &format!("{p}.self_attn."), &layer.in_proj, "in_proj_weight", "in_proj_bias");
            linear(&mut map, &format!("{p}.self_attn.out_proj"), &layer.out_proj, ".weight", ".bias");
            linear(&mut map, &format!("{p}.linear1"), &layer.linear1, ".weight", ".bias");
            linear(&mut map, &format!("{p}.linear2"), &layer.linear2, ".weight", ".bias");
            for (norm, ln) in [("norm1", &layer.norm1), ("norm2", &layer.norm2)] {
                let d = ln.gamma.len();
                map.insert(format!("{p}.{norm}.weight"), Tensor::new(vec![d], ln.gamma.clone()));
                map.insert(format!("{p}.{norm}.bias"), Tensor::new(vec![d], ln.beta.clone()));
            }
        }
        let table = Tensor::new(vec![n.timestep_table, 1, n.latent], self.timestep_table.clone());
        map.insert("sequence_pos_encoder.pe".into(), table.clone());
        map.insert("embed_timestep.sequence_pos_encoder.pe".into(), table);
        map.insert("rel_pos.inv_freq".into(), Tensor::new(vec![self.inv_freq.len()], self.inv_freq.clone()));
        debug_assert_eq!(keys::check(&map, &self.config), Ok(()));
        map
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{Variant, Workspace};

    pub(crate) fn tiny(variant: Variant) -> ModelConfig {
        let mut c = ModelConfig::published(variant);
        let n = &mut c.network;
        (n.features, n.latent, n.layers, n.heads, n.ff, n.seed_frames) = (12, 16, 2, 2, 32, 4);
        (n.frames, n.local_window, n.local_heads, n.style_latent, n.audio_latent) = (22, 11, 2, 4, 8);
        n.timestep_table = 1000;
        (c.audio.dim, c.text.dim) = (10, 6);
        c
    }

    #[test]
    fn init_is_deterministic_in_range_and_round_trips_through_tensors() {
        for variant in Variant::ALL {
            let config = tiny(variant);
            let w = Weights::init(config.clone(), 7);
            let map = w.to_tensors();
            assert_eq!(keys::check(&map, &config), Ok(()));
            assert_eq!(map, Weights::init(config.clone(), 7).to_tensors());
            assert_ne!(map, Weights::init(config.clone(), 8).to_tensors());
            let back = Weights::from_tensors(map.clone(), config.clone(), "test").unwrap();
            assert_eq!(back.to_tensors(), map);
            let fuse = &map["input_process2.weight"];
            let bound = 1.0 / (fuse.shape[1] as f32).sqrt();
            assert!(fuse.data.iter().all(|v| v.abs() <= bound));
            assert!(
                fuse.data.iter().any(|v| v.abs() > 0.9 * bound),
                "U(-1/sqrt(in), 1/sqrt(in)) fills its range"
            );
            assert!(map["seqTransEncoder.layers.1.self_attn.in_proj_bias"].data.iter().all(|&v| v == 0.0));
            assert!(map["seqTransEncoder.layers.0.norm2.weight"].data.iter().all(|&v| v == 1.0));
        }
    }

    #[test]
    fn init_weights_run_forward() {
        let config = tiny(Variant::Ohgesture);
        let n = config.network.clone();
        let net = crate::Denoiser::new(Weights::init(config.clone(), 1));
        let (b, f) = (2, n.frames);
        let x: Vec<f32> = (0..b * n.features * f).map(|i| (i as f32 * 0.1).sin()).collect();
        let seed = vec![0.5; b * n.features * n.seed_frames];
        let audio = vec![0.25; b * f * config.audio.dim];
        let text = vec![-0.5; b * f * config.text.dim];
        let style = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let inp = crate::Inputs {
            x: crate::View::new("x", &x, [b, n.features, 1, f]).unwrap(),
            t: crate::View::new("t", &[3, 900], [b]).unwrap(),
            seed: crate::View::new("seed", &seed, [b, n.features, 1, n.seed_frames]).unwrap(),
            style: crate::View::new("style", &style, [b, 6]).unwrap(),
            audio: crate::View::new("audio", &audio, [b, f, config.audio.dim]).unwrap(),
            text: Some(crate::View::new("text", &text, [b, f, config.text.dim]).unwrap()),
            mask_local: None,
        };
        let mut out = vec![0.0; x.len()];
        net.forward(&inp, &[false, false], &mut Workspace::default(), &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()) && out.iter().any(|v| v.abs() > 1e-3));
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn buffers_match_the_golden_state_dict() {
        let Some(pt) = fileio::fixture("golden/dsg_random_init_state_dict.pt") else { return };
        let golden = crate::Checkpoint::load(&pt, None).unwrap();
        let n = &golden.config.network;
        let table = timestep_table(n.timestep_table, n.latent);
        let want = &golden.tensors["embed_timestep.sequence_pos_encoder.pe"].data;
        let worst = table.iter().zip(want).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-3, "timestep table max |Δ| {worst}");
        let inv = rotary_inv_freq(n.latent / n.local_heads);
        let want = &golden.tensors["rel_pos.inv_freq"].data;
        let worst = inv.iter().zip(want).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-6, "inv_freq max relative |Δ| {worst}");
    }
}
