//! Where a network runs, as the command line names it: `cpu` (the hand-tuned CPU path), `flex` (burn's
//! pure-Rust CPU backend: the reference network), `wgpu` / `wgpu:N` (burn on a wgpu adapter).

use std::fmt;
use std::str::FromStr;

/// One device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceSpec {
    /// The hand-written kernels of this workspace (the `kernels` crate).
    Cpu,
    /// burn's flex backend (cargo feature `burn`).
    Flex,
    /// burn on wgpu (cargo feature `wgpu`): `None` = the default adapter (a discrete GPU first;
    /// `CUBECL_WGPU_DEFAULT_DEVICE` picks another; Mesa's lavapipe on a machine without a GPU),
    /// `Some(n)` = the n-th discrete GPU.
    Wgpu(Option<usize>),
}

impl DeviceSpec {
    /// Parses a comma-separated list such as `wgpu:0,wgpu:1`; every entry distinct, `cpu` alone.
    pub fn parse_list(list: &str) -> Result<Vec<DeviceSpec>, String> {
        let devices =
            list.split(',').map(str::trim).map(str::parse).collect::<Result<Vec<DeviceSpec>, _>>()?;
        if devices.len() > 1 && devices.contains(&DeviceSpec::Cpu) {
            return Err(format!("{list:?}: cpu trains on one device (its threads use every core)"));
        }
        if let Some(d) = devices.iter().enumerate().find_map(|(i, d)| devices[..i].contains(d).then_some(d)) {
            return Err(format!("{list:?}: {d} is listed twice"));
        }
        Ok(devices)
    }
}

impl FromStr for DeviceSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("device {s:?}: expected cpu, flex, wgpu or wgpu:N (N = a discrete GPU's index)");
        match s.split_once(':') {
            None => match s {
                "cpu" => Ok(DeviceSpec::Cpu),
                "flex" => Ok(DeviceSpec::Flex),
                "wgpu" => Ok(DeviceSpec::Wgpu(None)),
                _ => Err(bad()),
            },
            Some(("wgpu", n)) => n.parse().map(|n| DeviceSpec::Wgpu(Some(n))).map_err(|_| bad()),
            Some(_) => Err(bad()),
        }
    }
}

impl fmt::Display for DeviceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceSpec::Cpu => f.write_str("cpu"),
            DeviceSpec::Flex => f.write_str("flex"),
            DeviceSpec::Wgpu(None) => f.write_str("wgpu"),
            DeviceSpec::Wgpu(Some(n)) => write!(f, "wgpu:{n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_parse_and_print() {
        for s in ["cpu", "flex", "wgpu", "wgpu:3"] {
            assert_eq!(s.parse::<DeviceSpec>().unwrap().to_string(), s);
        }
        for s in ["gpu", "wgpu:", "wgpu:x", "flex:1", ""] {
            assert!(s.parse::<DeviceSpec>().unwrap_err().contains("expected cpu, flex"), "{s}");
        }
        assert_eq!(
            DeviceSpec::parse_list("wgpu:0, wgpu:1").unwrap(),
            [DeviceSpec::Wgpu(Some(0)), DeviceSpec::Wgpu(Some(1))]
        );
        assert!(DeviceSpec::parse_list("wgpu:0,wgpu:0").unwrap_err().contains("listed twice"));
        assert!(DeviceSpec::parse_list("cpu,flex").unwrap_err().contains("one device"));
    }
}
