//! Parameter names: the tensors each variant needs (in OHGesture names, our canonical form), the
//! DiffuseStyleGesture ↔ OHGesture renames (`golden/dsg_to_ohg_key_map.json`), and the check that a state
//! dict fits a configuration.

use crate::{ModelConfig, TensorMap, Variant};

/// DSG prefix → OHGesture prefix. Every other key is spelled the same in both code bases.
pub const DSG_TO_OHG: [(&str, &str); 3] = [
    ("WavEncoder.", "speech_linear_encoder."),
    ("embed_style.", "style_linear_encoder."),
    ("embed_text.", "seed_gesture_linear."),
];

/// Keys only OHGesture has (the 300→64 text projection).
pub const TEXT_PREFIX: &str = "text_linear_encoder.";

/// Which code base's parameter names a state dict uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Naming {
    Dsg,
    Ohg,
}

impl Naming {
    /// The naming of `keys`, or `None` when they have no name that only one code base uses.
    pub fn detect<'a>(keys: impl IntoIterator<Item = &'a str> + Clone) -> Result<Option<Naming>, String> {
        let has = |f: &dyn Fn(&str) -> bool| keys.clone().into_iter().any(f);
        let dsg = has(&|k| DSG_TO_OHG.iter().any(|(d, _)| k.starts_with(d)));
        let ohg = has(&|k| k.starts_with(TEXT_PREFIX) || DSG_TO_OHG.iter().any(|(_, o)| k.starts_with(o)));
        match (dsg, ohg) {
            (true, true) => Err("the keys mix DiffuseStyleGesture and OHGesture names".into()),
            (true, false) => Ok(Some(Naming::Dsg)),
            (false, true) => Ok(Some(Naming::Ohg)),
            (false, false) => Ok(None),
        }
    }

    /// The naming the peer code uses for `variant` (how we write checkpoint folders).
    pub fn of(variant: Variant) -> Naming {
        if variant.has_text() {
            Naming::Ohg
        } else {
            Naming::Dsg
        }
    }

    /// The variant a bare checkpoint with this naming is: an OHGesture-keyed one is the published,
    /// per-token model.
    pub fn default_variant(self) -> Variant {
        match self {
            Naming::Dsg => Variant::Dsg,
            Naming::Ohg => Variant::OhgestureCompat,
        }
    }
}

/// The OHGesture (canonical) name of a DSG key.
pub fn dsg_to_ohg(key: &str) -> String {
    for (dsg, ohg) in DSG_TO_OHG {
        if let Some(rest) = key.strip_prefix(dsg) {
            return format!("{ohg}{rest}");
        }
    }
    key.to_string()
}

/// The DSG name of a canonical key (text keys have none and stay as they are).
pub fn ohg_to_dsg(key: &str) -> String {
    for (dsg, ohg) in DSG_TO_OHG {
        if let Some(rest) = key.strip_prefix(ohg) {
            return format!("{dsg}{rest}");
        }
    }
    key.to_string()
}

/// Renames every key of `map` from `naming` to canonical names.
pub fn to_canonical(map: TensorMap, naming: Naming) -> TensorMap {
    match naming {
        Naming::Ohg => map,
        Naming::Dsg => map.into_iter().map(|(k, v)| (dsg_to_ohg(&k), v)).collect(),
    }
}

/// Renames every canonical key of `map` to `naming`.
pub fn from_canonical(map: TensorMap, naming: Naming) -> TensorMap {
    match naming {
        Naming::Ohg => map,
        Naming::Dsg => map.into_iter().map(|(k, v)| (ohg_to_dsg(&k), v)).collect(),
    }
}

/// Every tensor the network of `config` needs, canonical name → shape (PyTorch layout).
pub fn expected(config: &ModelConfig) -> Vec<(String, Vec<usize>)> {
    let n = &config.network;
    let d = n.latent;
    let mut keys: Vec<(String, Vec<usize>)> = Vec::new();
    let linear = |keys: &mut Vec<(String, Vec<usize>)>, name: &str, out: usize, inp: usize| {
        keys.push((format!("{name}.weight"), vec![out, inp]));
        keys.push((format!("{name}.bias"), vec![out]));
    };
    linear(&mut keys, "speech_linear_encoder.audio_feature_map", n.audio_latent, config.audio.dim);
    if config.variant.has_text() {
        linear(&mut keys, "text_linear_encoder.text_feature_map", n.audio_latent, config.text.dim);
    }
    linear(&mut keys, "embed_timestep.time_embed.0", d, d);
    linear(&mut keys, "embed_timestep.time_embed.2", d, d);
    linear(&mut keys, "style_linear_encoder", n.style_latent, config.styles());
    linear(&mut keys, "seed_gesture_linear", d - n.style_latent, n.features * n.seed_frames);
    linear(&mut keys, "input_process.poseEmbedding", d, n.features);
    linear(&mut keys, "input_process2", d, 2 * d + n.audio_latent);
    linear(&mut keys, "output_process.poseFinal", n.features, d);
    for i in 0..n.layers {
        let p = format!("seqTransEncoder.layers.{i}");
        linear(&mut keys, &format!("{p}.self_attn.out_proj"), d, d);
        linear(&mut keys, &format!("{p}.linear1"), n.ff, d);
        linear(&mut keys, &format!("{p}.linear2"), d, n.ff);
        keys.push((format!("{p}.self_attn.in_proj_weight"), vec![3 * d, d]));
        keys.push((format!("{p}.self_attn.in_proj_bias"), vec![3 * d]));
        for norm in ["norm1", "norm2"] {
            keys.push((format!("{p}.{norm}.weight"), vec![d]));
            keys.push((format!("{p}.{norm}.bias"), vec![d]));
        }
    }
    for pe in ["sequence_pos_encoder.pe", "embed_timestep.sequence_pos_encoder.pe"] {
        keys.push((pe.to_string(), vec![n.timestep_table, 1, d]));
    }
    keys.push(("rel_pos.inv_freq".to_string(), vec![d / n.local_heads / 2]));
    keys
}

/// Checks that `map` (canonical names) holds exactly the tensors of `config`, with their shapes.
/// The error lists every missing key, every unexpected key and every shape mismatch.
pub fn check(map: &TensorMap, config: &ModelConfig) -> Result<(), String> {
    let want = expected(config);
    let mut details = String::new();
    let missing: Vec<&str> =
        want.iter().filter(|(k, _)| !map.contains_key(k)).map(|(k, _)| k.as_str()).collect();
    let unexpected: Vec<&str> =
        map.keys().filter(|k| !want.iter().any(|(w, _)| w == *k)).map(String::as_str).collect();
    let shapes: Vec<String> = want
        .iter()
        .filter_map(|(k, s)| {
            map.get(k).filter(|t| &t.shape != s).map(|t| format!("{k}: {:?}, expected {s:?}", t.shape))
        })
        .collect();
    for (what, list) in [("missing keys", missing.join(", ")), ("unexpected keys", unexpected.join(", "))] {
        if !list.is_empty() {
            details.push_str(&format!("\n  {what}: {list}"));
        }
    }
    if !shapes.is_empty() {
        details.push_str(&format!("\n  shape mismatches: {}", shapes.join("; ")));
    }
    if details.is_empty() {
        Ok(())
    } else {
        Err(details)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Tensor;

    #[test]
    fn published_key_counts() {
        assert_eq!(expected(&ModelConfig::published(Variant::Dsg)).len(), 115);
        assert_eq!(expected(&ModelConfig::published(Variant::OhgestureCompat)).len(), 117);
    }

    #[test]
    fn renames_are_inverse_and_detected() {
        for (k, _) in expected(&ModelConfig::published(Variant::Dsg)) {
            assert_eq!(dsg_to_ohg(&ohg_to_dsg(&k)), k);
        }
        assert_eq!(dsg_to_ohg("embed_text.weight"), "seed_gesture_linear.weight");
        assert_eq!(Naming::detect(["embed_style.bias", "rel_pos.inv_freq"]), Ok(Some(Naming::Dsg)));
        assert_eq!(Naming::detect(["text_linear_encoder.x"]), Ok(Some(Naming::Ohg)));
        assert_eq!(Naming::detect(["rel_pos.inv_freq"]), Ok(None));
        assert!(Naming::detect(["embed_style.bias", "style_linear_encoder.bias"]).is_err());
    }

    #[test]
    fn check_lists_every_problem() {
        let config = ModelConfig::published(Variant::Dsg);
        let mut map: TensorMap = expected(&config)
            .into_iter()
            .map(|(k, s)| (k, Tensor::new(s.clone(), vec![0.0; s.iter().product()])))
            .collect();
        assert_eq!(check(&map, &config), Ok(()));
        map.remove("rel_pos.inv_freq");
        map.remove("input_process2.bias");
        map.insert("extra.weight".into(), Tensor::new(vec![1], vec![0.0]));
        map.insert("style_linear_encoder.weight".into(), Tensor::new(vec![64, 7], vec![0.0; 448]));
        let err = check(&map, &config).unwrap_err();
        for needle in ["rel_pos.inv_freq", "input_process2.bias", "extra.weight", "[64, 7], expected [64, 6]"]
        {
            assert!(err.contains(needle), "{needle} not in {err}");
        }
    }
}
