//! Tensor names: Hugging Face `WavLMModel` names are canonical; the original microsoft/unilm
//! `WavLM-Large.pt` names (golden `wavlm_key_map_hf_to_unilm.json`) and the two spellings of the
//! weight-normalised positional conv are mapped onto them.

/// The canonical (HF) name of a tensor, given its name in an HF or unilm state dict. A leading
/// `wavlm.` (HF task heads such as `WavLMForCTC`) is dropped. The positional conv's weight norm is
/// named `weight_g` / `weight_v` (HF `parametrizations.weight.original0` / `original1`).
pub fn canonical_name(name: &str) -> String {
    let name = name.strip_prefix("wavlm.").unwrap_or(name);
    let name = name
        .replace("pos_conv_embed.conv.parametrizations.weight.original0", "pos_conv_embed.conv.weight_g")
        .replace("pos_conv_embed.conv.parametrizations.weight.original1", "pos_conv_embed.conv.weight_v");
    match name.as_str() {
        "mask_emb" => return "masked_spec_embed".into(),
        "layer_norm.weight" | "layer_norm.bias" => return format!("feature_projection.{name}"),
        _ => {}
    }
    if let Some(rest) = name.strip_prefix("post_extract_proj.") {
        return format!("feature_projection.projection.{rest}");
    }
    if let Some(rest) = name.strip_prefix("encoder.pos_conv.0.") {
        return format!("encoder.pos_conv_embed.conv.{rest}");
    }
    if let Some(rest) = name.strip_prefix("feature_extractor.conv_layers.") {
        return conv_layer_name(rest);
    }
    if let Some(rest) = name.strip_prefix("encoder.layers.") {
        return encoder_layer_name(rest);
    }
    name
}

/// `N.0.weight` → `N.conv.weight`, `N.2.1.{weight,bias}` → `N.layer_norm.*` (unilm's
/// `Sequential(conv, dropout, Sequential(transpose, LayerNorm, transpose), GELU)`).
fn conv_layer_name(rest: &str) -> String {
    let (n, tail) = rest.split_once('.').unwrap_or((rest, ""));
    let tail = if let Some(p) = tail.strip_prefix("0.") {
        format!("conv.{p}")
    } else if let Some(p) = tail.strip_prefix("2.1.") {
        format!("layer_norm.{p}")
    } else {
        tail.to_string()
    };
    format!("feature_extractor.conv_layers.{n}.{tail}")
}

fn encoder_layer_name(rest: &str) -> String {
    let (n, tail) = rest.split_once('.').unwrap_or((rest, ""));
    const RULES: [(&str, &str); 8] = [
        ("self_attn.grep_a", "attention.gru_rel_pos_const"),
        ("self_attn.grep_linear.", "attention.gru_rel_pos_linear."),
        ("self_attn.relative_attention_bias.", "attention.rel_attn_embed."),
        ("self_attn_layer_norm.", "layer_norm."),
        ("self_attn.", "attention."),
        ("fc1.", "feed_forward.intermediate_dense."),
        ("fc2.", "feed_forward.output_dense."),
        ("final_layer_norm.", "final_layer_norm."),
    ];
    let tail = RULES
        .iter()
        .find_map(|(from, to)| tail.strip_prefix(from).map(|p| format!("{to}{p}")))
        .unwrap_or_else(|| tail.to_string());
    format!("encoder.layers.{n}.{tail}")
}

#[cfg(test)]
mod tests {
    use super::canonical_name;

    #[test]
    fn unilm_names_map_to_hf() {
        let cases = [
            ("mask_emb", "masked_spec_embed"),
            ("feature_extractor.conv_layers.3.0.weight", "feature_extractor.conv_layers.3.conv.weight"),
            ("feature_extractor.conv_layers.0.2.1.bias", "feature_extractor.conv_layers.0.layer_norm.bias"),
            ("layer_norm.weight", "feature_projection.layer_norm.weight"),
            ("post_extract_proj.bias", "feature_projection.projection.bias"),
            ("encoder.pos_conv.0.weight_v", "encoder.pos_conv_embed.conv.weight_v"),
            ("encoder.layers.5.self_attn.grep_a", "encoder.layers.5.attention.gru_rel_pos_const"),
            (
                "encoder.layers.0.self_attn.relative_attention_bias.weight",
                "encoder.layers.0.attention.rel_attn_embed.weight",
            ),
            ("encoder.layers.2.self_attn_layer_norm.weight", "encoder.layers.2.layer_norm.weight"),
            ("encoder.layers.2.self_attn.k_proj.bias", "encoder.layers.2.attention.k_proj.bias"),
            ("encoder.layers.2.fc2.weight", "encoder.layers.2.feed_forward.output_dense.weight"),
            ("encoder.layer_norm.bias", "encoder.layer_norm.bias"),
            ("wavlm.encoder.layers.1.layer_norm.bias", "encoder.layers.1.layer_norm.bias"),
            (
                "encoder.pos_conv_embed.conv.parametrizations.weight.original0",
                "encoder.pos_conv_embed.conv.weight_g",
            ),
        ];
        for (from, to) in cases {
            assert_eq!(canonical_name(from), to, "{from}");
            assert_eq!(canonical_name(to), to, "HF names are already canonical: {to}");
        }
    }
}
