//! Which kernels the products take: the best this machine has (AVX-512, else AVX2, else the
//! reference loops; simd128 in wasm), or the one the environment variable `RACER_KERNELS` names,
//! so tests and benchmarks can run each path the CPU has. Every path gives the same bits.

use std::sync::atomic::{AtomicU8, Ordering};

use crate::nn::NnError;

/// The environment variable that forces a kernel path: `reference`, `avx2` or `avx512`
/// (`simd128` in wasm, where no environment is read). Unset or empty: the best path.
pub const KERNELS_VAR: &str = "RACER_KERNELS";

/// A set of product kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelPath {
    /// The plain loops (natively compiled a second time with AVX2, picked where the CPU has
    /// it, which only widens them).
    Reference,
    /// The x86_64 AVX2 kernels (no FMA).
    Avx2,
    /// The x86_64 AVX-512F kernels.
    Avx512,
    /// The wasm simd128 kernels, built in when the wasm build enables simd128.
    Simd128,
}

impl KernelPath {
    /// Every path, best first.
    pub const ALL: [KernelPath; 4] = [
        KernelPath::Simd128,
        KernelPath::Avx512,
        KernelPath::Avx2,
        KernelPath::Reference,
    ];

    /// The path's name, as `RACER_KERNELS` spells it.
    pub fn name(self) -> &'static str {
        match self {
            KernelPath::Reference => "reference",
            KernelPath::Avx2 => "avx2",
            KernelPath::Avx512 => "avx512",
            KernelPath::Simd128 => "simd128",
        }
    }

    /// The path named `name`, if any.
    pub fn from_name(name: &str) -> Option<KernelPath> {
        KernelPath::ALL.into_iter().find(|p| p.name() == name)
    }

    /// True if this build on this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            KernelPath::Reference => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => std::is_x86_feature_detected!("avx512f"),
            KernelPath::Simd128 => cfg!(all(target_arch = "wasm32", target_feature = "simd128")),
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// The best path this machine can run.
    pub fn best() -> KernelPath {
        KernelPath::ALL
            .into_iter()
            .find(|p| p.supported())
            .unwrap_or(KernelPath::Reference)
    }

    /// The paths this machine can run, best first.
    pub fn supported_paths() -> Vec<KernelPath> {
        KernelPath::ALL
            .into_iter()
            .filter(|p| p.supported())
            .collect()
    }

    /// The path a request names: none (or an empty one) asks for the best path. An unknown
    /// name, or a path this machine cannot run, is an error that lists the paths it can.
    pub fn choose(request: Option<&str>) -> Result<KernelPath, NnError> {
        let request = request.map(str::trim).unwrap_or("");
        if request.is_empty() {
            return Ok(KernelPath::best());
        }
        let here = || {
            KernelPath::supported_paths()
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        match KernelPath::from_name(request) {
            Some(p) if p.supported() => Ok(p),
            Some(p) => Err(NnError(format!(
                "{KERNELS_VAR}={}: this machine cannot run the {} kernels; it can run {}",
                p.name(),
                p.name(),
                here()
            ))),
            None => Err(NnError(format!(
                "{KERNELS_VAR}={}: not a kernel path; this machine can run {}",
                crate::text::excerpt(&format!("{request:?}")),
                here()
            ))),
        }
    }

    /// The path `RACER_KERNELS` asks for ([`KernelPath::choose`]); a value that is not text is
    /// an error too. wasm reads no environment: there this is the best path.
    pub fn requested() -> Result<KernelPath, NnError> {
        #[cfg(target_arch = "wasm32")]
        return Ok(KernelPath::best());
        #[cfg(not(target_arch = "wasm32"))]
        match std::env::var(KERNELS_VAR) {
            Ok(v) => KernelPath::choose(Some(&v)),
            Err(std::env::VarError::NotPresent) => KernelPath::choose(None),
            Err(std::env::VarError::NotUnicode(v)) => Err(NnError(format!(
                "{KERNELS_VAR} is not text: {}",
                crate::text::excerpt(&format!("{v:?}"))
            ))),
        }
    }

    /// The path every product of this process takes: [`KernelPath::requested`] when first
    /// asked, kept from then on; the best path if the request is an error (`racer` refuses
    /// such a request before any work, with that error).
    pub fn active() -> KernelPath {
        match ACTIVE.load(Ordering::Relaxed) {
            0 => {
                let p = KernelPath::requested().unwrap_or_else(|_| KernelPath::best());
                ACTIVE.store(p.code(), Ordering::Relaxed);
                p
            }
            code => KernelPath::from_code(code),
        }
    }

    fn code(self) -> u8 {
        match self {
            KernelPath::Reference => 1,
            KernelPath::Avx2 => 2,
            KernelPath::Avx512 => 3,
            KernelPath::Simd128 => 4,
        }
    }

    fn from_code(code: u8) -> KernelPath {
        match code {
            2 => KernelPath::Avx2,
            3 => KernelPath::Avx512,
            4 => KernelPath::Simd128,
            _ => KernelPath::Reference,
        }
    }
}

/// [`KernelPath::active`]'s choice once made (0: not yet). Two threads asking at once compute
/// the same choice.
static ACTIVE: AtomicU8 = AtomicU8::new(0);
