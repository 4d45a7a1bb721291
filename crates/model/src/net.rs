//! The denoiser as burn modules (cargo feature `burn`): the reference definition of the network
//! (PEERS.md §A.4), on any burn device — flex (burn's pure-Rust CPU backend), wgpu (Vulkan, Metal,
//! DirectX; Mesa's lavapipe without a GPU) — with gradients where the device has autodiff on.
//!
//! The hand-tuned CPU forward ([`crate::Denoiser`]) and the training tape are the fast CPU paths; their
//! tests hold them to this definition. Parameters load from and save to the same [`Weights`], so a
//! checkpoint folder is the same whichever path wrote it.
//!
//! Shapes in comments: `B` batch, `F` frames, `T = F + 1` tokens, `d` latent, `H` heads, `W` local
//! windows of `w` frames.

use burn::module::{Module, Param};
use burn::tensor::activation::{gelu, silu, softmax};
use burn::tensor::{Device, Tensor, TensorData};

use crate::attention::visible_local_key;
use crate::denoiser::check_inputs;
use crate::weights::{EncoderLayer, LayerNorm, Linear, Weights};
use crate::{Batch, DeviceSpec, Error, Inputs, ModelConfig, Result};

/// `y = x·w + b`: `w` `[d_in, d_out]`, `b` `[d_out]`.
#[derive(Module, Debug)]
pub struct Dense {
    pub w: Param<Tensor<2>>,
    pub b: Param<Tensor<1>>,
}

impl Dense {
    fn new(l: &Linear, device: &Device) -> Self {
        Self {
            w: Param::from_data(TensorData::new(l.rows(), [l.d_in, l.d_out]), device),
            b: Param::from_data(TensorData::new(l.b.clone(), [l.d_out]), device),
        }
    }

    fn linear(&self) -> Linear {
        Linear::from_rows(self.w.dims()[0], read(self.w.val()), read(self.b.val()))
    }

    /// `x·w + b` over the last axis of a rank-3 `x`.
    fn apply3(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, n, k] = x.dims();
        self.apply2(x.reshape([b * n, k])).reshape([b, n, self.b.dims()[0]])
    }

    /// `x·w + b` of a rank-2 `x`.
    fn apply2(&self, x: Tensor<2>) -> Tensor<2> {
        x.matmul(self.w.val()) + self.b.val().unsqueeze::<2>()
    }
}

/// LayerNorm over the last axis (biased variance, as PyTorch).
#[derive(Module, Debug)]
pub struct Norm {
    pub gamma: Param<Tensor<1>>,
    pub beta: Param<Tensor<1>>,
}

impl Norm {
    fn new(n: &LayerNorm, device: &Device) -> Self {
        let len = n.gamma.len();
        Self {
            gamma: Param::from_data(TensorData::new(n.gamma.clone(), [len]), device),
            beta: Param::from_data(TensorData::new(n.beta.clone(), [len]), device),
        }
    }

    fn layer_norm(&self) -> LayerNorm {
        LayerNorm { gamma: read(self.gamma.val()), beta: read(self.beta.val()) }
    }

    fn apply(&self, x: Tensor<3>, eps: f32) -> Tensor<3> {
        let centred = x.clone() - x.mean_dim(2);
        let var = (centred.clone() * centred.clone()).mean_dim(2);
        let normed = centred / var.add_scalar(eps).sqrt();
        normed * self.gamma.val().unsqueeze::<3>() + self.beta.val().unsqueeze::<3>()
    }
}

/// One post-norm `nn.TransformerEncoderLayer`; `in_proj` has output columns `[q | k | v]`.
#[derive(Module, Debug)]
pub struct Layer {
    pub in_proj: Dense,
    pub out_proj: Dense,
    pub linear1: Dense,
    pub linear2: Dense,
    pub norm1: Norm,
    pub norm2: Norm,
}

/// What the network holds that is not trained: the configuration and the two sinusoid buffers.
#[derive(Debug, Clone)]
struct Fixed {
    config: ModelConfig,
    /// `[timestep_table, d]`.
    timestep_table: Vec<f32>,
    /// One rotary inverse frequency per pair of a local head.
    inv_freq: Vec<f32>,
}

/// The network: every trainable tensor as a burn parameter, in the modules of PEERS.md §A.4.
#[derive(Module, Debug)]
pub struct Net {
    pub time1: Dense,
    pub time2: Dense,
    pub style: Dense,
    pub seed: Dense,
    pub input: Dense,
    pub audio: Dense,
    pub text: Option<Dense>,
    pub fuse: Dense,
    pub layers: Vec<Layer>,
    pub output: Dense,
    #[module(skip)]
    fixed: Fixed,
}

impl Net {
    /// Copies `weights` to `device` (an autodiff device makes the parameters trainable).
    pub fn new(weights: &Weights, device: &Device) -> Self {
        let dense = |l: &Linear| Dense::new(l, device);
        let layer = |l: &EncoderLayer| Layer {
            in_proj: dense(&l.in_proj),
            out_proj: dense(&l.out_proj),
            linear1: dense(&l.linear1),
            linear2: dense(&l.linear2),
            norm1: Norm::new(&l.norm1, device),
            norm2: Norm::new(&l.norm2, device),
        };
        Self {
            time1: dense(&weights.time1),
            time2: dense(&weights.time2),
            style: dense(&weights.style),
            seed: dense(&weights.seed),
            input: dense(&weights.input),
            audio: dense(&weights.audio),
            text: weights.text.as_ref().map(dense),
            fuse: dense(&weights.fuse),
            layers: weights.layers.iter().map(layer).collect(),
            output: dense(&weights.output),
            fixed: Fixed {
                config: weights.config.clone(),
                timestep_table: weights.timestep_table.clone(),
                inv_freq: weights.inv_freq.clone(),
            },
        }
    }

    /// The parameters read back into [`Weights`] (unpacked).
    pub fn weights(&self) -> Weights {
        let layer = |l: &Layer| EncoderLayer {
            in_proj: l.in_proj.linear(),
            out_proj: l.out_proj.linear(),
            linear1: l.linear1.linear(),
            linear2: l.linear2.linear(),
            norm1: l.norm1.layer_norm(),
            norm2: l.norm2.layer_norm(),
        };
        let f = &self.fixed;
        Weights {
            config: f.config.clone(),
            audio: self.audio.linear(),
            text: self.text.as_ref().map(Dense::linear),
            timestep_table: f.timestep_table.clone(),
            time1: self.time1.linear(),
            time2: self.time2.linear(),
            style: self.style.linear(),
            seed: self.seed.linear(),
            input: self.input.linear(),
            fuse: self.fuse.linear(),
            inv_freq: f.inv_freq.clone(),
            layers: self.layers.iter().map(layer).collect(),
            output: self.output.linear(),
        }
    }

    pub fn config(&self) -> &ModelConfig {
        &self.fixed.config
    }

    /// The device the parameters are on.
    pub fn device(&self) -> Device {
        self.output.b.val().device()
    }

    /// x̂0 `[B, F, features]` of a frame-major batch; `mask_local` `(B, F)` removes keys of the local
    /// attention (true = keep; `None` = all kept).
    pub fn forward(&self, batch: &Batch<'_>, mask_local: Option<&[bool]>) -> Tensor<3> {
        let n = &self.fixed.config.network;
        let device = self.device();
        let b = batch.batch;
        let f = batch.x_t.len() / (b * n.features);
        let cond = self.condition(batch, &device); // [B, d]
        let x = upload(batch.x_t, [b, f, n.features], &device);
        let audio_dim = batch.audio.len() / (b * f);
        let audio = self.audio.apply3(upload(batch.audio, [b, f, audio_dim], &device));
        let audio = match (&self.text, batch.text) {
            (Some(l), Some(t)) => audio + l.apply3(upload(t, [b, f, t.len() / (b * f)], &device)),
            _ => audio,
        };
        let cond_rows = cond.clone().unsqueeze_dim::<3>(1).expand([b, f, n.latent]);
        let fused = Tensor::cat(vec![cond_rows, self.input.apply3(x), audio], 2);
        let local = self.rotary(self.fuse.apply3(fused), 0); // [B, F, d]
        let local = self.rotary(self.local_attention(local, mask_local), 1);
        let mut h = Tensor::cat(vec![cond.unsqueeze_dim::<3>(1), local], 1); // [B, T, d]
        for layer in &self.layers {
            h = self.encoder_layer(layer, h);
        }
        self.output.apply3(h.narrow(1, 1, f))
    }

    /// x̂0 `(B, features, 1, F)` for the peers' layout, read back, with the null condition where
    /// `uncond` (as [`crate::Denoiser::forward`]).
    pub fn infer(&self, inp: &Inputs<'_>, uncond: &[bool]) -> Result<Vec<f32>> {
        check_inputs(&self.fixed.config, inp)?;
        if uncond.len() != inp.batch() {
            let message = format!("{} flags for a batch of {}", uncond.len(), inp.batch());
            return Err(Error::input("uncond", message));
        }
        let features = self.fixed.config.network.features;
        let (b, f, x) = (inp.batch(), inp.frames(), inp.x.data());
        let mut x_t = vec![0.0; x.len()];
        for s in 0..b {
            for c in 0..features {
                for r in 0..f {
                    x_t[(s * f + r) * features + c] = x[(s * features + c) * f + r];
                }
            }
        }
        let t: Vec<usize> = inp.t.data().iter().map(|&t| t as usize).collect();
        let keep: Vec<bool> = uncond.iter().map(|u| !u).collect();
        let batch = Batch {
            batch: b,
            x_t: &x_t,
            t: &t,
            seed: inp.seed.data(),
            style: inp.style.data(),
            audio: inp.audio.data(),
            text: inp.text.map(|v| v.data()),
            keep_style: &keep,
            keep_seed: &keep,
        };
        let y = self.forward(&batch, inp.mask_local.map(|v| v.data())).swap_dims(1, 2); // [B, features, F]
        y.into_data()
            .try_into_vec::<f32>()
            .map_err(|e| Error::input("device", format!("reading the output back: {e:?}")))
    }

    /// emb_t + [style ‖ seed] `[B, d]`: the style embedding zeroed where `keep_style` is false, the
    /// seed input zeroed where `keep_seed` is false.
    fn condition(&self, batch: &Batch<'_>, device: &Device) -> Tensor<2> {
        let (n, table) = (&self.fixed.config.network, &self.fixed.timestep_table);
        let (b, d) = (batch.batch, n.latent);
        let pe: Vec<f32> = batch.t.iter().flat_map(|&t| &table[t * d..(t + 1) * d]).copied().collect();
        let emb_t = self.time2.apply2(silu(self.time1.apply2(upload(&pe, [b, d], device))));
        let flags = |keep: &[bool]| {
            let ones: Vec<f32> = keep.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
            upload(&ones, [b, 1], device)
        };
        let styles = batch.style.len() / b;
        let style = self.style.apply2(upload(batch.style, [b, styles], device)) * flags(batch.keep_style);
        let seed_in = upload(batch.seed, [b, n.features * n.seed_frames], device) * flags(batch.keep_seed);
        emb_t + Tensor::cat(vec![style, self.seed.apply2(seed_in)], 1)
    }

    /// GPT-NeoX rotate-half rotation of every local head, frame r at position `first + r`.
    fn rotary(&self, x: Tensor<3>, first: usize) -> Tensor<3> {
        let device = x.device();
        let [b, f, d] = x.dims();
        let heads = self.fixed.config.network.local_heads;
        let half = d / heads / 2;
        let inv_freq = &self.fixed.inv_freq;
        let angles: Vec<f32> =
            (0..f).flat_map(|r| inv_freq.iter().map(move |&w| (first + r) as f32 * w)).collect();
        let table = |g: fn(f32) -> f32| {
            let values: Vec<f32> = angles.iter().map(|&a| g(a)).collect();
            upload(&values, [1, f, 1, half], &device)
        };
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
        let n = &self.fixed.config.network;
        let device = x.device();
        let [b, f, d] = x.dims();
        let (heads, w) = (n.local_heads, n.local_window);
        let (hd, windows) = (d / heads, f / w);
        // [B, H, W, w, hd]
        let q = x.reshape([b, f, heads, hd]).swap_dims(1, 2).reshape([b, heads, windows, w, hd]);
        let pad = Tensor::<5>::full([b, heads, 1, w, hd], -1.0, &device);
        let previous = Tensor::cat(vec![pad, q.clone().narrow(2, 0, windows - 1)], 2);
        let keys = Tensor::cat(vec![previous, q.clone()], 3); // [B, H, W, 2w, hd]
        let scores = q.matmul(keys.clone().swap_dims(3, 4)).mul_scalar((hd as f32).powf(-0.5));
        let allowed = upload(&local_keys_allowed(w, b, f, mask), [b, 1, windows, w, 2 * w], &device);
        let masked = scores * allowed.clone() + (allowed.neg().add_scalar(1.0)).mul_scalar(-f32::MAX);
        let out = softmax(masked, 4).matmul(keys); // [B, H, W, w, hd]
        out.reshape([b, heads, f, hd]).swap_dims(1, 2).reshape([b, f, d])
    }

    /// One post-norm encoder layer over `h` `[B, T, d]`.
    fn encoder_layer(&self, l: &Layer, h: Tensor<3>) -> Tensor<3> {
        let n = &self.fixed.config.network;
        let [b, t, d] = h.dims();
        let qkv = l.in_proj.apply3(h.clone()); // [B, T, 3d]
        let attn = if self.fixed.config.variant.attends_over_time() {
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
        let h = l.norm1.apply(h + l.out_proj.apply3(attn), eps);
        let ff = l.linear2.apply3(gelu(l.linear1.apply3(h.clone())));
        l.norm2.apply(h + ff, eps)
    }
}

/// [`Net`] on a device as a [`crate::Predictor`] (the lock makes it shareable between threads; the
/// device serialises the passes anyway).
pub struct OnDevice {
    config: ModelConfig,
    net: std::sync::Mutex<Net>,
}

impl OnDevice {
    pub fn new(weights: &Weights, device: DeviceSpec) -> Result<Self> {
        let net = Net::new(weights, &open(device)?);
        Ok(Self { config: weights.config.clone(), net: std::sync::Mutex::new(net) })
    }
}

impl crate::Predictor for OnDevice {
    fn config(&self) -> &ModelConfig {
        &self.config
    }

    fn predict(
        &self,
        inp: &Inputs<'_>,
        uncond: &[bool],
        _: &mut crate::Workspace,
        out: &mut [f32],
    ) -> Result<()> {
        let net = self.net.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let y = net.infer(inp, uncond)?;
        if out.len() != y.len() {
            return Err(Error::input("out", format!("{} values, expected {}", out.len(), y.len())));
        }
        out.copy_from_slice(&y);
        Ok(())
    }
}

/// 1 where query frame p may see key slot j (j < w: the previous window), else 0: `(B, W, w, 2w)`.
fn local_keys_allowed(w: usize, b: usize, f: usize, mask: Option<&[bool]>) -> Vec<f32> {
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

fn upload<const D: usize>(data: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(data.to_vec(), shape), device)
}

/// A tensor's values on the host.
pub fn read<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("an f32 tensor")
}

/// Opens `spec` as a burn device: an error names a backend this build lacks, or an adapter wgpu
/// cannot open (burn panics there; the panic is caught and reported).
pub fn open(spec: DeviceSpec) -> Result<Device> {
    let device = match spec {
        DeviceSpec::Cpu => {
            return Err(Error::input("device", "cpu is the hand-written network, not a burn device"))
        }
        DeviceSpec::Flex => Device::flex(),
        DeviceSpec::Wgpu(index) => wgpu(index)?,
    };
    let probe = device.clone();
    std::panic::catch_unwind(move || read(Tensor::<1>::zeros([1], &probe))).map_err(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        let hint = "a machine without a GPU needs a Vulkan driver such as Mesa's lavapipe (Debian: mesa-vulkan-drivers)";
        Error::input("device", format!("{spec} could not be opened ({why}); {hint}"))
    })?;
    Ok(device)
}

#[cfg(feature = "wgpu")]
fn wgpu(index: Option<usize>) -> Result<Device> {
    use burn::tensor::DeviceKind;
    Ok(Device::wgpu(index.map_or(DeviceKind::DefaultDevice, DeviceKind::DiscreteGpu)))
}

#[cfg(not(feature = "wgpu"))]
fn wgpu(_: Option<usize>) -> Result<Device> {
    Err(Error::input("device", "this build has no wgpu backend (build with --features wgpu)"))
}
