//! Pass 3, raw obscurance (DESIGN.md §3.3), driving `obscurance.wgsl`: a full-screen
//! triangle into the RGBA8 AO + key target, one fragment per pixel, the 2×2 quad's
//! differences from fine derivatives. The falloff kernel is an override constant, so there
//! is one pipeline per kernel (and one for the horizon estimator), each compiled the first
//! time a setting needs it: the key of [`ObscurancePass::pipeline`], as Bevy's
//! `SsaoPipelineKey`.
//!
//! Departure from DESIGN.md §3.3, which has a compute invocation own each 2×2 quad: a
//! fragment quad *is* that quad (quads start at even x and y), so `dpdxFine` / `dpdyFine`
//! give the CPU's differences C(x|1) − C(x&!1) exactly, with four times the threads in
//! flight and no per-quad arrays (docs/PERFORMANCE.md, "Issue 18"); a partner past an odd
//! image edge is rebuilt from the pixel's own z, as the CPU does.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::constants::{HORIZON_KERNEL, MAX_SAMPLES};
use sao::obscurance::SpiralTap;
use sao::{Estimator, Falloff, SaoUniforms};

use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};
use crate::pass::AO_KEY_FORMAT;

/// The pass's WGSL, without the prelude that [`shader`] puts in front.
const SOURCE: &str = include_str!("obscurance.wgsl");

/// Bytes of the spiral-tap uniform array (`array<SpiralTap, MAX_SAMPLES>`).
pub(crate) const TAPS_BYTES: u64 = (MAX_SAMPLES as usize * size_of::<SpiralTap>()) as u64;

/// Pipeline labels by key index: the four falloffs of the sum estimator, then the horizon.
const LABELS: [&str; 5] = [
    "sao.obscurance.a",
    "sao.obscurance.b",
    "sao.obscurance.c",
    "sao.obscurance.d",
    "sao.obscurance.horizon",
];

/// Layout and per-kernel pipelines of the obscurance pass.
#[derive(Debug)]
pub(crate) struct ObscurancePass {
    layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    pipelines: [OnceLock<wgpu::RenderPipeline>; 5],
}

impl ObscurancePass {
    pub(crate) fn new(device: &wgpu::Device) -> ObscurancePass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.obscurance"),
            entries: &[
                uniform_entry(
                    0,
                    wgpu::ShaderStages::FRAGMENT,
                    size_of::<SaoUniforms>() as u64,
                    true,
                ),
                uniform_entry(1, wgpu::ShaderStages::FRAGMENT, TAPS_BYTES, false),
                texture_entry(
                    2,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
            ],
        });
        ObscurancePass {
            layout,
            module: OnceLock::new(),
            pipelines: Default::default(),
        }
    }

    /// The pipeline for one falloff kernel of the sum estimator, or the horizon estimator,
    /// compiled on first use with the kernel as the `FALLOFF` override constant.
    pub(crate) fn pipeline(
        &self,
        ctx: &Ctx,
        estimator: Estimator,
        falloff: Falloff,
    ) -> &wgpu::RenderPipeline {
        let kernel = match estimator {
            Estimator::Sum => falloff.index(),
            Estimator::Horizon => HORIZON_KERNEL,
        } as usize;
        self.pipelines[kernel].get_or_init(|| {
            let module = self
                .module
                .get_or_init(|| fullscreen_shader(&ctx.device, "sao.obscurance", SOURCE));
            fullscreen_pipeline(
                ctx,
                LABELS[kernel],
                &[&self.layout],
                module,
                "obscurance",
                &[("FALLOFF", kernel as f64)],
                &[color_target(AO_KEY_FORMAT, wgpu::ColorWrites::ALL)],
            )
        })
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        for (pipeline, label) in self.pipelines.iter().zip(LABELS) {
            if pipeline.get().is_some() {
                out.push(label);
            }
        }
    }

    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        taps: &wgpu::Buffer,
        pyramid: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.obscurance",
            &self.layout,
            [
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                taps.as_entire_binding(),
                wgpu::BindingResource::TextureView(pyramid),
            ],
        )
    }

    /// Records the pass into a render pass whose target is the AO + key texture: one
    /// fragment per pixel; `offset` picks the view's uniforms.
    pub(crate) fn record(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        (estimator, falloff): (Estimator, Falloff),
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.pipeline(ctx, estimator, falloff));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    //! The per-pixel rotation of `obscurance.wgsl` run on the GPU against the CPU: the
    //! shader's own `rotation_turns` and `cos_sin_turns`, compiled with the generated prelude
    //! exactly as the pass compiles them, driven by a probe entry point appended to the
    //! source.

    use std::f64::consts::TAU;

    use crate::prelude::with_prelude;
    use crate::{Error, GpuSao};

    /// Appended to the obscurance source: writes, per (x, y), the turns, the angle in
    /// radians (turns × the prelude's TURN_TO_RADIANS) and the (cos, sin) the pass rotates
    /// its taps by. Bindings 4 and 5 leave the pass's own 0..=3 alone; the derived layout
    /// holds only what this entry point uses.
    const PROBE: &str = r#"
@group(0) @binding(4) var<storage, read> probe_pixels: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read_write> probe_out: array<vec4<u32>>;

@compute @workgroup_size(64)
fn probe_rotation(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= arrayLength(&probe_pixels) {
        return;
    }
    let p = probe_pixels[i];
    let turns = rotation_turns(p.x, p.y);
    let angle = f32(turns) * TURN_TO_RADIANS;
    let cs = cos_sin_turns(turns);
    probe_out[i] = vec4<u32>(turns, bitcast<u32>(angle), bitcast<u32>(cs.x), bitcast<u32>(cs.y));
}
"#;

    /// The rotation as a fraction of a turn, from DESIGN.md §3.3 and not from the crates:
    /// h = (3x) XOR (y + x·y) and turns = h · 0x976FC894, all wrapping mod 2³².
    fn design_turns(x: u32, y: u32) -> u32 {
        let h = x.wrapping_mul(3) ^ y.wrapping_add(x.wrapping_mul(y));
        h.wrapping_mul(0x976F_C894)
    }

    /// Pixels to probe: every pixel of a 128×128 corner (all quad parities, small
    /// coordinates); the far corners and a strided sweep of 1080p, 4K, 8K, 16K and 32K
    /// frames; coordinates around 2¹⁶ (where x·y wraps) and the ends of u32 (where 3x
    /// wraps); and seeded random pairs over all of u32 and over 0..16384.
    fn probe_pixels() -> Vec<[u32; 2]> {
        let mut pixels = Vec::new();
        for y in 0..128 {
            for x in 0..128 {
                pixels.push([x, y]);
            }
        }
        for (w, h) in [
            (1920, 1080),
            (3840, 2160),
            (7680, 4320),
            (15360, 8640),
            (32768, 32768),
        ] {
            for y in h - 8..h {
                for x in w - 64..w {
                    pixels.push([x, y]);
                }
            }
            for y in (0..h).step_by(h as usize / 37) {
                for x in (0..w).step_by(w as usize / 61) {
                    pixels.push([x, y]);
                }
            }
        }
        let edges = [
            65_535,
            65_536,
            65_537,
            92_681, // x·x just above 2³²
            100_000,
            1 << 20,
            1 << 24,
            1_431_655_765, // 3x just below 2³²
            1_431_655_766, // 3x just above
            1 << 31,
            u32::MAX - 1,
            u32::MAX,
        ];
        for &y in &edges {
            for &x in &edges {
                pixels.push([x, y]);
                pixels.push([x, y & 0x3fff]);
                pixels.push([x & 0x3fff, y]);
            }
        }
        let mut state = 0x5A0_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 32) as u32
        };
        for _ in 0..16384 {
            pixels.push([next(), next()]);
        }
        for _ in 0..16384 {
            pixels.push([next() & 0x3fff, next() & 0x3fff]);
        }
        pixels
    }

    /// A device from [`GpuSao::new`], as the parity tests get theirs: `None` (said loudly)
    /// without an adapter, a panic under `SAO_REQUIRE_GPU=1`.
    fn gpu() -> Option<GpuSao> {
        match GpuSao::new() {
            Ok(g) => {
                eprintln!("{}", g.describe_adapter());
                Some(g)
            }
            Err(e @ Error::NoAdapter(_)) => {
                if std::env::var("SAO_REQUIRE_GPU").as_deref() == Ok("1") {
                    panic!("SAO_REQUIRE_GPU=1 but no GPU adapter: {e}");
                }
                eprintln!("skipped: no GPU adapter (set SAO_REQUIRE_GPU=1 to fail instead)");
                None
            }
            Err(e) => panic!("a GPU adapter exists but SAO could not start on it: {e}"),
        }
    }

    /// Runs [`PROBE`] over `pixels`: (turns, angle, cos, sin) per pixel.
    fn run_probe(g: &GpuSao, pixels: &[[u32; 2]]) -> Vec<(u32, f32, f32, f32)> {
        use wgpu::util::DeviceExt;
        let device = g.device();
        let mut source = with_prelude(super::SOURCE);
        source.push_str(PROBE);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sao.obscurance rotation probe"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("sao.obscurance rotation probe"),
            layout: None,
            module: &module,
            entry_point: Some("probe_rotation"),
            compilation_options: Default::default(),
            cache: None,
        });
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe pixels"),
            contents: bytemuck::cast_slice(pixels),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let bytes = (pixels.len() * 16) as u64;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe out"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe staging"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups((pixels.len() as u32).div_ceil(64), 1, 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, bytes);
        g.queue().submit([encoder.finish()]);
        let (send, receive) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| send.send(r).unwrap());
        device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        receive.recv().unwrap().unwrap();
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&staging.get_mapped_range(..).unwrap());
        words
            .chunks_exact(4)
            .map(|t| {
                (
                    t[0],
                    f32::from_bits(t[1]),
                    f32::from_bits(t[2]),
                    f32::from_bits(t[3]),
                )
            })
            .collect()
    }

    /// Tolerance on the shader's cos and sin against the true cos/sin (in f64) of
    /// 2π·turns/2³²: the polynomial's truncation (< 4e-8), the f32 rounding of its angle
    /// (i32 → f32, which WGSL lets round to either neighbour, and × TURN_TO_RADIANS: about
    /// 2.5 ulp of |a| ≤ π/4, ≤ 1.2e-7) and of the Horner steps (≤ 1e-7, fused or not):
    /// 2.5 ulp of 1. Lavapipe measures 1e-7. A wrong quadrant or sign is off by up to 2;
    /// dropping the a⁸ term of cos errs by 5e-7, the a⁹ term of sin by 3.3e-7.
    const COS_SIN_TOLERANCE: f64 = 3e-7;

    /// Tolerance on the angle, in ulps of the CPU's: WGSL lets `f32(turns)` round to either
    /// neighbour where the turn count needs more than 24 bits (the CPU's `as f32` rounds to
    /// nearest), and one ulp of the turns is up to two of the correctly rounded product.
    const ANGLE_ULPS: u32 = 2;

    #[test]
    fn wgsl_rotation_matches_the_cpu_for_every_probed_pixel() {
        let Some(g) = gpu() else { return };
        let pixels = probe_pixels();
        let out = run_probe(&g, &pixels);
        assert_eq!(out.len(), pixels.len());
        let (mut worst_cs, mut worst_angle, mut exact_cs) = (0.0f64, 0u32, 0usize);
        for (&[x, y], &(turns, angle, cos, sin)) in pixels.iter().zip(&out) {
            // The integer hash: bit-exact, wrapping included.
            let want = design_turns(x, y);
            assert_eq!(
                turns, want,
                "rotation_turns({x}, {y}): gpu {turns:#010x}, DESIGN §3.3 {want:#010x}"
            );
            let cpu = sao::obscurance::rotation_angle(x, y);
            let ulps = angle.to_bits().abs_diff(cpu.to_bits());
            assert!(
                ulps <= ANGLE_ULPS,
                "angle at ({x}, {y}): gpu {angle:e}, cpu rotation_angle {cpu:e} ({ulps} ulps)"
            );
            worst_angle = worst_angle.max(ulps);
            let phi = TAU * want as f64 / 4_294_967_296.0;
            let err = (cos as f64 - phi.cos()).abs().max((sin as f64 - phi.sin()).abs());
            assert!(
                err <= COS_SIN_TOLERANCE,
                "cos_sin_turns at ({x}, {y}), φ = {phi}: gpu ({cos}, {sin}), true ({}, {}); |Δ| {err:e}",
                phi.cos(),
                phi.sin()
            );
            worst_cs = worst_cs.max(err);
            // Bit-equal to the true value rounded to f32: how often the polynomial is exact.
            exact_cs += usize::from(cos == phi.cos() as f32 && sin == phi.sin() as f32);
        }
        eprintln!(
            "rotation over {} pixels: turns bit-exact, angle within {worst_angle} ulp, \
             cos/sin max |Δ| {worst_cs:.2e} from the truth ({exact_cs} correctly rounded)",
            pixels.len()
        );
    }
}
