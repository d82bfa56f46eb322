//! `--backend`: which implementation runs the passes. Everything that knows about
//! backends is in this module, so adding one touches nothing else.
//!
//! `cpu` is the `sao` crate, the reference. `gpu` is `sao-wgpu`, not built into this binary
//! yet. `auto` picks the best one built in: the CPU for now.

use clap::ValueEnum;

use crate::usage;

/// The `--backend` flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ValueEnum)]
pub enum Backend {
    /// The best backend built in (today the CPU).
    #[default]
    Auto,
    /// The `sao` crate on the CPU, the reference implementation.
    Cpu,
    /// The wgpu compute backend.
    Gpu,
}

impl std::str::FromStr for Backend {
    type Err = String;

    fn from_str(s: &str) -> Result<Backend, String> {
        <Backend as ValueEnum>::from_str(s, true)
            .map_err(|_| format!("unknown backend {s:?} (auto, cpu, gpu)"))
    }
}

impl Backend {
    /// The backend `auto` stands for, or an error if this one is not available.
    pub fn resolve(self) -> anyhow::Result<Backend> {
        match self {
            Backend::Auto | Backend::Cpu => Ok(Backend::Cpu),
            Backend::Gpu => Err(usage(
                "GPU backend not built in yet: use --backend cpu (the sao-wgpu crate is not wired into the CLI)",
            )),
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
        }
    }
}

/// A running backend with its reusable storage: one per thread of work.
#[derive(Debug)]
pub struct Engine {
    backend: Backend,
    cpu: sao::Sao,
}

impl Engine {
    /// Starts `backend` (resolved) with `settings`.
    pub fn new(backend: Backend, settings: sao::Settings) -> anyhow::Result<Engine> {
        let backend = backend.resolve()?;
        let cpu = sao::Sao::new(settings).map_err(|e| usage(format!("invalid settings: {e}")))?;
        Ok(Engine { backend, cpu })
    }

    /// The backend actually running (never `Auto`).
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// Runs all passes; returns the visibility (1 = unoccluded), row-major.
    pub fn compute(
        &mut self,
        depth: &sao::DepthImage<'_>,
        projection: &sao::Projection,
    ) -> Result<&[f32], sao::Error> {
        self.cpu.compute(depth, projection)
    }

    /// Per-pass times of the last frame.
    pub fn timings(&self) -> sao::PassTimings {
        self.cpu.timings()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_is_cpu_and_gpu_says_why_not() {
        assert_eq!(Backend::Auto.resolve().unwrap(), Backend::Cpu);
        assert_eq!(Backend::Cpu.resolve().unwrap(), Backend::Cpu);
        let e = Backend::Gpu.resolve().unwrap_err();
        assert!(e.to_string().starts_with("GPU backend not built in yet"), "{e}");
        let engine = Engine::new(Backend::Auto, sao::Settings::pc()).unwrap();
        assert_eq!(engine.backend().name(), "cpu");
    }
}
