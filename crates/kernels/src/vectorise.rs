//! [`vectorised_fn!`]: one body, compiled for each instruction set, dispatched at run time.

/// Defines a function whose body is compiled once per instruction set (AVX-512F, AVX2 + FMA, the
/// target's baseline) and runs the one of this process ([`crate::Isa::current`]), so that its loops are
/// vectorised for it. The body is a plain function inlined into each variant: helpers it calls must be
/// `#[inline(always)]` to be vectorised with it. Parameters are plain `name: Type` pairs.
#[macro_export]
macro_rules! vectorised_fn {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            match $crate::Isa::current() {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `Isa::current` names only an instruction set this CPU has.
                $crate::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above.
                $crate::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => body($($arg),*),
            }
        }
    };
}
