//! The instruction sets the kernels are compiled for, and the proof that the CPU has one.
//!
//! An [`Isa`] value can only be made by detection ([`Isa::new`], [`Isa::best`],
//! [`Isa::available`]) or be one of the two that every CPU runs ([`Isa::REFERENCE`],
//! [`Isa::PORTABLE`]): its field is private. So safe code that holds an `Isa` of kind AVX-512
//! is on a CPU with AVX-512, and the `*_with(isa, …)` pass functions may run that code.
//!
//! ```compile_fail,E0451
//! // Building one by hand does not compile: the kind is private.
//! let isa = sao::Isa { kind: sao::IsaKind::Avx512 };
//! ```

use std::fmt;

/// Which kernels: what an [`Isa`] runs. Naming a kind proves nothing; [`Isa::new`] checks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum IsaKind {
    /// The plain scalar reference functions, one pixel at a time.
    Reference,
    /// Lane code compiled for the baseline target (SSE2 on x86-64), 8 lanes.
    Portable,
    /// AVX2 with FMA, 8 lanes.
    Avx2,
    /// AVX-512 (F, BW, CD, DQ, VL) with AVX2 and FMA, 16 lanes (the passes that have no
    /// AVX-512 kernel of their own run the AVX2 one).
    Avx512,
}

impl IsaKind {
    /// Every kind, slowest first.
    pub const ALL: [IsaKind; 4] = [
        IsaKind::Reference,
        IsaKind::Portable,
        IsaKind::Avx2,
        IsaKind::Avx512,
    ];

    /// The lowercase name `SAO_ISA` takes: `reference`, `portable`, `avx2`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            IsaKind::Reference => "reference",
            IsaKind::Portable => "portable",
            IsaKind::Avx2 => "avx2",
            IsaKind::Avx512 => "avx512",
        }
    }

    /// The kind called `name` ([`IsaKind::name`]), if any.
    pub fn from_name(name: &str) -> Option<IsaKind> {
        IsaKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether this CPU can run the kernels of this kind (run-time feature detection).
    pub fn is_available(self) -> bool {
        match self {
            IsaKind::Reference | IsaKind::Portable => true,
            #[cfg(target_arch = "x86_64")]
            IsaKind::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            IsaKind::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512cd")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

impl fmt::Display for IsaKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An instruction set that this CPU has been found to run: the kernels the passes use.
///
/// Every `Isa` gives the same bits; they differ only in speed.
///
/// ```
/// use sao::{Isa, IsaKind};
/// let best = Isa::best(); // what `Sao::new` picks
/// assert!(best.kind().is_available());
/// // A kind this CPU lacks gives no Isa at all.
/// assert_eq!(Isa::new(IsaKind::Avx512).is_some(), IsaKind::Avx512.is_available());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Isa {
    // Private: the only proof that the kind was detected.
    kind: IsaKind,
}

impl Isa {
    /// The scalar reference path, which every CPU runs.
    pub const REFERENCE: Isa = Isa {
        kind: IsaKind::Reference,
    };

    /// Lane code for the baseline target, which every CPU runs.
    pub const PORTABLE: Isa = Isa {
        kind: IsaKind::Portable,
    };

    /// `kind`, if this CPU can run it.
    pub fn new(kind: IsaKind) -> Option<Isa> {
        kind.is_available().then_some(Isa { kind })
    }

    /// Which kernels this is.
    pub fn kind(self) -> IsaKind {
        self.kind
    }

    /// Its name, as [`IsaKind::name`].
    pub fn name(self) -> &'static str {
        self.kind.name()
    }

    /// The fastest instruction set this CPU has, ignoring `SAO_ISA`.
    pub fn detected() -> Isa {
        [IsaKind::Avx512, IsaKind::Avx2]
            .into_iter()
            .find_map(Isa::new)
            .unwrap_or(Isa::PORTABLE)
    }

    /// The instruction set the passes use by default: [`Isa::detected`], unless the
    /// environment variable `SAO_ISA` names one (`reference`, `portable`, `avx2`, `avx512`)
    /// that this CPU runs. A name this CPU cannot run, or no known name, is ignored: the
    /// variable picks among available kernels for benchmarks and tests, and never makes
    /// unavailable code run.
    pub fn best() -> Isa {
        std::env::var("SAO_ISA")
            .ok()
            .and_then(|name| IsaKind::from_name(name.trim()))
            .and_then(Isa::new)
            .unwrap_or_else(Isa::detected)
    }

    /// Every instruction set this CPU runs, slowest first.
    pub fn available() -> Vec<Isa> {
        IsaKind::ALL.into_iter().filter_map(Isa::new).collect()
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_isa_exists_exactly_for_the_kinds_this_cpu_runs() {
        for kind in IsaKind::ALL {
            assert_eq!(Isa::new(kind).is_some(), kind.is_available(), "{kind}");
            assert_eq!(IsaKind::from_name(kind.name()), Some(kind));
        }
        assert!(Isa::available().iter().all(|i| i.kind().is_available()));
        assert!(Isa::detected().kind().is_available());
        assert_eq!(IsaKind::from_name("avx1024"), None);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn detection_agrees_with_the_cpu_flags() {
        // Linux only: elsewhere there is no /proc/cpuinfo to compare with.
        let Ok(cpuinfo) = std::fs::read_to_string("/proc/cpuinfo") else {
            return;
        };
        let flags = |names: &[&str]| {
            let line = cpuinfo.lines().find(|l| l.starts_with("flags")).unwrap_or("");
            names.iter().all(|f| line.split_whitespace().any(|w| w == *f))
        };
        let avx2 = flags(&["avx2", "fma"]);
        let avx512 = avx2 && flags(&["avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"]);
        assert_eq!(IsaKind::Avx2.is_available(), avx2);
        assert_eq!(IsaKind::Avx512.is_available(), avx512);
    }
}
