//! Which instruction set the kernels run on: detected once, or forced by `OHGESTURE_KERNELS`.

use std::sync::OnceLock;

/// An instruction set the kernels are written for, widest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// AVX-512F: 12 × 32 product tiles in 32 zmm registers.
    Avx512,
    /// AVX2 with FMA (Haswell, Zen and later): 6 × 16 product tiles in 16 ymm registers.
    Avx2,
    /// Any CPU: the `gemm` crate's products and loops the compiler vectorises for the target's baseline.
    Portable,
}

/// The variable that forces a path.
pub const ENV: &str = "OHGESTURE_KERNELS";

impl Isa {
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Portable];

    /// The name `OHGESTURE_KERNELS` takes.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Portable => "portable",
        }
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx512 | Isa::Avx2 => false,
            Isa::Portable => true,
        }
    }

    /// The paths this CPU can run, widest first.
    pub fn supported_all() -> Vec<Isa> {
        Self::ALL.into_iter().filter(|isa| isa.supported()).collect()
    }

    /// The widest path this CPU can run.
    pub fn detect() -> Isa {
        Self::ALL.into_iter().find(|isa| isa.supported()).unwrap_or(Isa::Portable)
    }

    /// The path of this process: `OHGESTURE_KERNELS` if set (and this CPU has it, else the widest one
    /// below it, with a warning), otherwise [`Isa::detect`]. Read once.
    pub fn current() -> Isa {
        static CURRENT: OnceLock<Isa> = OnceLock::new();
        *CURRENT.get_or_init(|| {
            let isa = std::env::var(ENV).ok().map_or_else(Isa::detect, |v| Isa::from_setting(&v));
            tracing::debug!(kernels = isa.name(), "CPU kernel path");
            isa
        })
    }

    /// The path a value of `OHGESTURE_KERNELS` asks for, as this CPU can run it.
    fn from_setting(value: &str) -> Isa {
        let value = value.trim().to_ascii_lowercase();
        if value.is_empty() || value == "auto" {
            return Isa::detect();
        }
        let Some(wanted) = Self::ALL.into_iter().find(|isa| isa.name() == value) else {
            tracing::warn!(
                "{ENV}={value:?} is none of auto, avx512, avx2, portable; using {}",
                Isa::detect()
            );
            return Isa::detect();
        };
        let isa = Self::ALL.into_iter().skip_while(|&i| i != wanted).find(|i| i.supported());
        let isa = isa.unwrap_or(Isa::Portable);
        if isa != wanted {
            tracing::warn!("{ENV}={value}: this CPU lacks {wanted}; using {isa}");
        }
        isa
    }

    /// Whether products run in this crate's register tiles (else through `gemm`), and so whether
    /// packing a weight into [`crate::Panels`] pays.
    pub fn has_tiles(self) -> bool {
        matches!(self, Isa::Avx512 | Isa::Avx2)
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_name_a_path_this_cpu_has() {
        assert_eq!(Isa::from_setting("portable"), Isa::Portable);
        assert_eq!(Isa::from_setting(" Auto "), Isa::detect());
        assert_eq!(Isa::from_setting("sse9"), Isa::detect());
        for isa in Isa::ALL {
            let got = Isa::from_setting(isa.name());
            assert!(got.supported());
            assert_eq!(got == isa, isa.supported(), "{isa} → {got}");
        }
        assert_eq!(Isa::supported_all().last(), Some(&Isa::Portable));
        assert!(Isa::current().supported());
    }
}
