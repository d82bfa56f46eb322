//! `--backend`: which implementation runs the passes. Everything that knows about
//! backends is in this module, so adding one touches nothing else.
//!
//! `cpu` is the `sao` crate, the reference. `gpu` is `sao-wgpu` (built in with the default
//! cargo feature `gpu`): its adapter comes from `WGPU_BACKEND` (e.g. `vulkan`). `auto` is
//! the CPU for now, which is always there and is what the numbers in the docs measure.

use clap::ValueEnum;

use crate::args::settings_error;
use crate::usage;

/// The `--backend` flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, ValueEnum)]
pub enum Backend {
    /// The CPU for now (always available).
    #[default]
    Auto,
    /// The `sao` crate on the CPU, the reference implementation.
    Cpu,
    /// The wgpu compute backend (`sao-wgpu`); the adapter is chosen by `WGPU_BACKEND`.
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
    /// The backend `auto` stands for, or a usage error if this one is not built in.
    pub fn resolve(self) -> anyhow::Result<Backend> {
        match self {
            Backend::Auto | Backend::Cpu => Ok(Backend::Cpu),
            Backend::Gpu if cfg!(feature = "gpu") => Ok(Backend::Gpu),
            Backend::Gpu => Err(usage(
                "GPU backend not built in: rebuild with the `gpu` feature or use --backend cpu",
            )),
        }
    }

    /// True when the backend's visibility is the float result; false for the GPU's, which
    /// is its 8-bit target read back (256 levels), so float outputs (.exr, .pfm, .npy,
    /// 16-bit PNG) would claim a precision it does not have.
    pub fn has_float_output(self) -> bool {
        !matches!(self, Backend::Gpu)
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

/// What engines of one backend share: for the GPU, the device and its pipelines, which are
/// slow to create. Make one per command, then one [`Engine`] per thread of work.
#[derive(Debug)]
pub struct Factory {
    #[cfg(feature = "gpu")]
    gpu: Option<sao_wgpu::GpuSao>,
}

impl Factory {
    /// Resolves `backend` and opens its device, if it has one.
    pub fn new(backend: Backend) -> anyhow::Result<Factory> {
        let backend = backend.resolve()?;
        #[cfg(not(feature = "gpu"))]
        let _ = backend;
        #[cfg(feature = "gpu")]
        let gpu = match backend {
            Backend::Gpu => Some(sao_wgpu::GpuSao::new().map_err(|e| match e {
                // A message of its own, so a script (or a test) can tell "no GPU here" from
                // a GPU that is there and fails.
                sao_wgpu::Error::NoAdapter(e) => anyhow::anyhow!(
                    "no GPU adapter ({e}): use --backend cpu, or pick another API with WGPU_BACKEND"
                ),
                other => anyhow::anyhow!("GPU backend: {other}"),
            })?),
            _ => None,
        };
        Ok(Factory {
            #[cfg(feature = "gpu")]
            gpu,
        })
    }

    /// One line describing the device: "cpu (N threads)" or the GPU adapter.
    pub fn describe(&self) -> String {
        #[cfg(feature = "gpu")]
        if let Some(g) = &self.gpu {
            return format!("gpu: {}", g.describe_adapter());
        }
        format!("cpu ({} threads)", rayon::current_num_threads())
    }

    /// An engine with `settings` (validated: a bad value is a usage error).
    pub fn engine(&self, settings: sao::Settings) -> anyhow::Result<Engine> {
        settings.validate().map_err(|e| settings_error(&e))?;
        #[cfg(feature = "gpu")]
        if let Some(g) = &self.gpu {
            return Ok(Engine {
                inner: Inner::Gpu {
                    gpu: Box::new(g.share()),
                    settings,
                    visibility: Vec::new(),
                    timings: Box::default(),
                    wall: std::time::Duration::ZERO,
                },
            });
        }
        let cpu = sao::Sao::new(settings).map_err(|e| settings_error(&e))?;
        Ok(Engine {
            inner: Inner::Cpu(Box::new(cpu)),
        })
    }
}

#[derive(Debug)]
enum Inner {
    Cpu(Box<sao::Sao>),
    #[cfg(feature = "gpu")]
    Gpu {
        gpu: Box<sao_wgpu::GpuSao>,
        settings: sao::Settings,
        visibility: Vec<f32>,
        // Boxed: with the half-resolution and temporal passes it outgrew the CPU variant.
        timings: Box<sao::PassTimings>,
        wall: std::time::Duration,
    },
}

/// A running backend with its reusable storage: one per thread of work.
#[derive(Debug)]
pub struct Engine {
    inner: Inner,
}

impl Engine {
    /// Shorthand for a one-engine [`Factory`].
    #[cfg(test)]
    pub fn new(backend: Backend, settings: sao::Settings) -> anyhow::Result<Engine> {
        Factory::new(backend)?.engine(settings)
    }

    /// The backend running.
    pub fn backend(&self) -> Backend {
        match self.inner {
            Inner::Cpu(_) => Backend::Cpu,
            #[cfg(feature = "gpu")]
            Inner::Gpu { .. } => Backend::Gpu,
        }
    }

    /// Runs all passes; returns the visibility (1 = unoccluded), row-major. The GPU's is
    /// its 8-bit target read back, `v/255` ([`Backend::has_float_output`]).
    pub fn compute(
        &mut self,
        depth: &sao::DepthImage<'_>,
        projection: &sao::Projection,
    ) -> anyhow::Result<&[f32]> {
        self.run(depth, projection, None)
    }

    /// [`Engine::compute`] for one frame of a sequence (`sao::Sao::compute_frame`): with
    /// temporal accumulation, `frame`'s view matrix reprojects the history.
    pub fn compute_frame(
        &mut self,
        depth: &sao::DepthImage<'_>,
        projection: &sao::Projection,
        frame: &sao::Frame<'_>,
    ) -> anyhow::Result<&[f32]> {
        self.run(depth, projection, Some(frame))
    }

    fn run(
        &mut self,
        depth: &sao::DepthImage<'_>,
        projection: &sao::Projection,
        frame: Option<&sao::Frame<'_>>,
    ) -> anyhow::Result<&[f32]> {
        match &mut self.inner {
            Inner::Cpu(sao) => Ok(match frame {
                Some(f) => sao.compute_frame(depth, projection, f)?,
                None => sao.compute(depth, projection)?,
            }),
            #[cfg(feature = "gpu")]
            Inner::Gpu {
                gpu,
                settings,
                visibility,
                timings,
                wall,
            } => {
                let frame = match frame {
                    Some(f) => gpu.compute_frame(depth, projection, settings, f),
                    None => gpu.compute(depth, projection, settings),
                }
                .map_err(|e| match e {
                    sao_wgpu::Error::Sao(e) => anyhow::Error::new(e),
                    other => anyhow::anyhow!("GPU backend: {other}"),
                })?;
                **timings = frame.timings.unwrap_or_default();
                *wall = frame.submit_to_done;
                *visibility = frame.visibility_f32();
                Ok(visibility)
            }
        }
    }

    /// Per-pass times of the last frame (GPU: timestamp queries; zero where the adapter has
    /// none).
    pub fn timings(&self) -> sao::PassTimings {
        match &self.inner {
            Inner::Cpu(sao) => sao.timings(),
            #[cfg(feature = "gpu")]
            Inner::Gpu { timings, .. } => **timings,
        }
    }
}

impl Engine {
    /// The last frame's time: the sum of the passes on the CPU; on the GPU the wall clock
    /// from submit to done (software adapters' timestamps do not bracket their work).
    pub fn frame_time(&self) -> std::time::Duration {
        match &self.inner {
            Inner::Cpu(sao) => sao.timings().total(),
            #[cfg(feature = "gpu")]
            Inner::Gpu { wall, .. } => *wall,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_is_cpu() {
        assert_eq!(Backend::Auto.resolve().unwrap(), Backend::Cpu);
        assert_eq!(Backend::Cpu.resolve().unwrap(), Backend::Cpu);
        assert_eq!("GPU".parse::<Backend>().unwrap(), Backend::Gpu);
        assert!("tpu".parse::<Backend>().is_err());
        let engine = Engine::new(Backend::Auto, sao::Settings::pc()).unwrap();
        assert_eq!(engine.backend().name(), "cpu");
        let bad = sao::Settings {
            radius: -1.0,
            ..sao::Settings::pc()
        };
        assert!(Engine::new(Backend::Cpu, bad).is_err());
    }
}
