//! The same network on burn's GPU backend (cargo feature `wgpu`): the forward pass of [`Denoiser`]
//! written in burn tensor operations, on any wgpu adapter (Vulkan, Metal, DirectX; Mesa's software
//! Vulkan, lavapipe, on machines without a GPU).
//!
//! Shapes in comments: `B` batch, `F` frames, `T = F + 1` tokens, `d` latent, `H` heads, `W` local
//! windows of `w` frames.
//!
//! [`Denoiser`]: crate::Denoiser

use crate::attention::visible_local_key;
use crate::denoiser::check_inputs;
use crate::weights::{LayerNorm, Linear, Weights};
use crate::{Error, Inputs, ModelConfig, Result};
use burn_tensor::activation::{gelu, silu, softmax};
pub use burn_tensor::{Device, DeviceKind};
use burn_tensor::{Tensor, TensorData};

/// A Linear layer on the device: `w` `[d_in, d_out]`, `b` `[d_out]`.
struct GpuLinear {
    w: Tensor<2>,
    b: Tensor<1>,
}

impl GpuLinear {
    fn new(l: &Linear, device: &Device) -> Self {
        let w: Vec<f32> = l.w.chunks(l.ld).take(l.d_in).flat_map(|row| &row[..l.d_out]).copied().collect();
        Self { w: upload(w, [l.d_in, l.d_out], device), b: upload(l.b.clone(), [l.d_out], device) }
    }

    /// `x·W + b` over the last axis of a rank-3 `x`.
    fn apply(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, n, k] = x.dims();
        self.apply2(x.reshape([b * n, k])).reshape([b, n, self.b.dims()[0]])
    }

    /// `x·W + b` of a rank-2 `x`.
    fn apply2(&self, x: Tensor<2>) -> Tensor<2> {
        x.matmul(self.w.clone()) + self.b.clone().unsqueeze::<2>()
    }
}

struct GpuNorm {
    gamma: Tensor<1>,
    beta: Tensor<1>,
}

impl GpuNorm {
    fn new(n: &LayerNorm, device: &Device) -> Self {
        let len = n.gamma.len();
        Self { gamma: upload(n.gamma.clone(), [len], device), beta: upload(n.beta.clone(), [len], device) }
    }

    /// LayerNorm over the last axis (biased variance, as PyTorch).
    fn apply(&self, x: Tensor<3>, eps: f32) -> Tensor<3> {
        let centred = x.clone() - x.mean_dim(2);
        let var = (centred.clone() * centred.clone()).mean_dim(2);
        let normed = centred / var.add_scalar(eps).sqrt();
        normed * self.gamma.clone().unsqueeze::<3>() + self.beta.clone().unsqueeze::<3>()
    }
}

struct GpuLayer {
    in_proj: GpuLinear,
    out_proj: GpuLinear,
    linear1: GpuLinear,
    linear2: GpuLinear,
    norm1: GpuNorm,
    norm2: GpuNorm,
}

/// The network's parameters on one device, and its configuration.
pub struct GpuDenoiser {
    config: ModelConfig,
    device: Device,
    timestep_table: Vec<f32>,
    inv_freq: Vec<f32>,
    time1: GpuLinear,
    time2: GpuLinear,
    style: GpuLinear,
    seed: GpuLinear,
    input: GpuLinear,
    audio: GpuLinear,
    text: Option<GpuLinear>,
    fuse: GpuLinear,
    layers: Vec<GpuLayer>,
    output: GpuLinear,
}

fn upload<const D: usize>(data: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(data, shape), device)
}

impl GpuDenoiser {
    /// Copies `weights` to `device`, for example `Device::wgpu(DeviceKind::DefaultDevice)`.
    pub fn new(weights: &Weights, device: Device) -> Self {
        let lin = |l: &Linear| GpuLinear::new(l, &device);
        let layers = weights
            .layers
            .iter()
            .map(|l| GpuLayer {
                in_proj: lin(&l.in_proj),
                out_proj: lin(&l.out_proj),
                linear1: lin(&l.linear1),
                linear2: lin(&l.linear2),
                norm1: GpuNorm::new(&l.norm1, &device),
                norm2: GpuNorm::new(&l.norm2, &device),
            })
            .collect();
        Self {
            config: weights.config.clone(),
            timestep_table: weights.timestep_table.clone(),
            inv_freq: weights.inv_freq.clone(),
            time1: lin(&weights.time1),
            time2: lin(&weights.time2),
            style: lin(&weights.style),
            seed: lin(&weights.seed),
            input: lin(&weights.input),
            audio: lin(&weights.audio),
            text: weights.text.as_ref().map(lin),
            fuse: lin(&weights.fuse),
            layers,
            output: lin(&weights.output),
            device,
        }
    }

    /// Copies `weights` to wgpu's default adapter (a discrete GPU first; `CUBECL_WGPU_DEFAULT_DEVICE`
    /// picks another), or says why there is none: burn panics when no adapter can be opened.
    pub fn on_default_adapter(weights: &Weights) -> Result<Self> {
        std::panic::catch_unwind(|| Self::new(weights, Device::wgpu(DeviceKind::DefaultDevice))).map_err(|panic| {
            let why = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Error::input("device", format!("no wgpu adapter could be opened ({why}); a machine without a GPU needs a Vulkan driver such as Mesa's lavapipe (Debian: mesa-vulkan-drivers)"))
        })
    }

    /// x̂0 `(B, features, 1, F)` for the batch, as [`crate::Denoiser::forward`] computes it.
    pub fn forward(&self, inp: &Inputs<'_>, uncond: &[bool]) -> Result<Vec<f32>> {
        check_inputs(&self.config, inp)?;
        if uncond.len() != inp.batch {
            return Err(Error::input(
                "uncond",
                format!("{} flags for a batch of {}", uncond.len(), inp.batch),
            ));
        }
        let n = &self.config.network;
        let (b, f) = (inp.batch, inp.frames);
        let cond = self.condition(inp, uncond); // [B, d]
        let x = upload(inp.x.to_vec(), [b, n.features, f], &self.device).swap_dims(1, 2);
        let audio = self.audio.apply(upload(inp.audio.to_vec(), [b, f, self.config.audio.dim], &self.device));
        let audio = match (&self.text, inp.text) {
            (Some(l), Some(t)) => {
                audio + l.apply(upload(t.to_vec(), [b, f, self.config.text.dim], &self.device))
            }
            _ => audio,
        };
        let cond_rows = cond.clone().unsqueeze_dim::<3>(1).expand([b, f, n.latent]);
        let fused = Tensor::cat(vec![cond_rows, self.input.apply(x), audio], 2);
        let local = self.rotary(self.fuse.apply(fused), 0); // [B, F, d]
        let local = self.rotary(self.local_attention(local, inp.mask_local), 1);
        let mut h = Tensor::cat(vec![cond.unsqueeze_dim::<3>(1), local], 1); // [B, T, d]
        for layer in &self.layers {
            h = self.encoder_layer(layer, h);
        }
        let y = self.output.apply(h.narrow(1, 1, f)).swap_dims(1, 2); // [B, features, F]
        y.into_data()
            .try_into_vec::<f32>()
            .map_err(|e| Error::input("gpu", format!("reading the output back: {e:?}")))
    }

    /// emb_t + [style ‖ seed], with the style zeroed and the seed input zeroed where `uncond`.
    fn condition(&self, inp: &Inputs<'_>, uncond: &[bool]) -> Tensor<2> {
        let n = &self.config.network;
        let (b, d) = (inp.batch, n.latent);
        let pe: Vec<f32> = inp
            .t
            .iter()
            .flat_map(|&t| &self.timestep_table[t as usize * d..(t as usize + 1) * d])
            .copied()
            .collect();
        let emb_t = self.time2.apply2(silu(self.time1.apply2(upload(pe, [b, d], &self.device))));
        let keep: Vec<f32> = uncond.iter().map(|&u| if u { 0.0 } else { 1.0 }).collect();
        let keep = upload(keep, [b, 1], &self.device);
        let styles = self.config.styles();
        let style = self.style.apply2(upload(inp.style.to_vec(), [b, styles], &self.device)) * keep.clone();
        let seed_in = upload(inp.seed.to_vec(), [b, n.features * n.seed_frames], &self.device) * keep;
        emb_t + Tensor::cat(vec![style, self.seed.apply2(seed_in)], 1)
    }

    /// GPT-NeoX rotate-half rotation of every local head, frame r at position `first + r`.
    fn rotary(&self, x: Tensor<3>, first: usize) -> Tensor<3> {
        let [b, f, d] = x.dims();
        let heads = self.config.network.local_heads;
        let half = d / heads / 2;
        let angles: Vec<f32> =
            (0..f).flat_map(|r| self.inv_freq.iter().map(move |&w| (first + r) as f32 * w)).collect();
        let table =
            |g: fn(f32) -> f32| upload(angles.iter().map(|&a| g(a)).collect(), [1, f, 1, half], &self.device);
        let (cos, sin) = (table(f32::cos), table(f32::sin));
        let x = x.reshape([b, f, heads, 2 * half]);
        let (x1, x2) = (x.clone().narrow(3, 0, half), x.narrow(3, half, half));
        let y1 = x1.clone() * cos.clone() - x2.clone() * sin.clone();
        let y2 = x2 * cos + x1 * sin;
        Tensor::cat(vec![y1, y2], 3).reshape([b, f, d])
    }

    /// Causal local attention, q = k = v = `x` `[B, F, d]`: query p of window w sees the keys of
    /// windows w−1 and w up to p; window 0's previous window is padding of value −1, which only the
    /// key mask removes (as in `attention::local_attention`).
    fn local_attention(&self, x: Tensor<3>, mask: Option<&[bool]>) -> Tensor<3> {
        let n = &self.config.network;
        let [b, f, d] = x.dims();
        let (heads, w) = (n.local_heads, n.local_window);
        let (hd, windows) = (d / heads, f / w);
        // [B, H, W, w, hd]
        let q = x.reshape([b, f, heads, hd]).swap_dims(1, 2).reshape([b, heads, windows, w, hd]);
        let pad = Tensor::<5>::full([b, heads, 1, w, hd], -1.0, &self.device);
        let previous = Tensor::cat(vec![pad, q.clone().narrow(2, 0, windows - 1)], 2);
        let keys = Tensor::cat(vec![previous, q.clone()], 3); // [B, H, W, 2w, hd]
        let scores = q.matmul(keys.clone().swap_dims(3, 4)).mul_scalar((hd as f32).powf(-0.5));
        let allowed = upload(self.local_keys_allowed(b, f, mask), [b, 1, windows, w, 2 * w], &self.device);
        let masked = scores * allowed.clone() + (allowed.neg().add_scalar(1.0)).mul_scalar(-f32::MAX);
        let out = softmax(masked, 4).matmul(keys); // [B, H, W, w, hd]
        out.reshape([b, heads, f, hd]).swap_dims(1, 2).reshape([b, f, d])
    }

    /// 1 where query frame p may see key slot j (j < w: the previous window), else 0: `(B, W, w, 2w)`.
    fn local_keys_allowed(&self, b: usize, f: usize, mask: Option<&[bool]>) -> Vec<f32> {
        let w = self.config.network.local_window;
        let all = vec![true; f];
        let mut allowed = Vec::with_capacity(b * f * 2 * w);
        for s in 0..b {
            let keep = mask.map_or(&all[..], |m| &m[s * f..(s + 1) * f]);
            for q in 0..f {
                allowed.extend((0..2 * w).map(|j| visible_local_key(q, j, w, keep).map_or(0.0, |_| 1.0)));
            }
        }
        allowed
    }

    /// One post-norm encoder layer over `h` `[B, T, d]`.
    fn encoder_layer(&self, l: &GpuLayer, h: Tensor<3>) -> Tensor<3> {
        let n = &self.config.network;
        let [b, t, d] = h.dims();
        let qkv = l.in_proj.apply(h.clone()); // [B, T, 3d]
        let attn = if self.config.variant.attends_over_time() {
            let hd = d / n.heads;
            let split =
                |i: usize| qkv.clone().narrow(2, i * d, d).reshape([b, t, n.heads, hd]).swap_dims(1, 2);
            let scores = split(0).matmul(split(1).swap_dims(2, 3)).mul_scalar((hd as f32).powf(-0.5));
            softmax(scores, 3).matmul(split(2)).swap_dims(1, 2).reshape([b, t, d])
        } else {
            // One key per query: attention returns the token's own value projection.
            qkv.narrow(2, 2 * d, d)
        };
        let eps = n.layer_norm_eps;
        let h = l.norm1.apply(h + l.out_proj.apply(attn), eps);
        let ff = l.linear2.apply(gelu(l.linear1.apply(h.clone())));
        l.norm2.apply(h + ff, eps)
    }
}
