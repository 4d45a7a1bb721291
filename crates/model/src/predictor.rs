//! What generation runs: x̂0 for a batch, on the hand-written CPU network or on the reference network
//! on a burn device, behind one trait.

use crate::{Denoiser, DeviceSpec, Inputs, ModelConfig, Result, Weights, Workspace};

/// A network that predicts x̂0.
pub trait Predictor: Send + Sync {
    fn config(&self) -> &ModelConfig;

    /// x̂0 for each sample into `out` `(B, features, 1, F)`; samples with `uncond[b]` get the null
    /// condition c∅ (as [`Denoiser::forward`], whose buffers `ws` holds; other networks ignore it).
    fn predict(&self, inp: &Inputs<'_>, uncond: &[bool], ws: &mut Workspace, out: &mut [f32]) -> Result<()>;
}

impl Predictor for Denoiser {
    fn config(&self) -> &ModelConfig {
        &self.weights.config
    }

    fn predict(&self, inp: &Inputs<'_>, uncond: &[bool], ws: &mut Workspace, out: &mut [f32]) -> Result<()> {
        self.forward(inp, uncond, ws, out)
    }
}

/// `weights` as a network on `device`: the CPU [`Denoiser`] for `cpu`, else the burn network there
/// (an error in a build without the `burn` feature).
pub fn open_predictor(weights: Weights, device: DeviceSpec) -> Result<Box<dyn Predictor>> {
    match device {
        DeviceSpec::Cpu => Ok(Box::new(Denoiser::new(weights))),
        #[cfg(feature = "burn")]
        burn => Ok(Box::new(crate::net::OnDevice::new(&weights, burn)?)),
        #[cfg(not(feature = "burn"))]
        burn => {
            let why = format!("{burn}: this build has no burn backend (build with --features burn, or wgpu)");
            Err(crate::Error::input("device", why))
        }
    }
}
