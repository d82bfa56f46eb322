//! The four passes of DESIGN.md §3 (the blur runs twice), and the two that half resolution and temporal
//! accumulation add (`sao::upsample`, `sao::temporal`), one module each, beside the WGSL it
//! drives: a pass owns what lives as long as the device (bind-group layout and pipeline) and
//! records its dispatches into a pass it is given. Bind-group entries follow each shader's
//! `@binding` order, listed atop its `.wgsl` file. The fragment passes share the vertex stage
//! of `fullscreen.wgsl`.

pub(crate) mod blur;
pub(crate) mod condition;
pub(crate) mod csz;
pub(crate) mod minify;
pub(crate) mod obscurance;
pub(crate) mod temporal;
pub(crate) mod upsample;

use std::borrow::Cow;
use std::num::NonZeroU64;

use sao::constants::WORKGROUP_SIZE;

use crate::prelude::with_prelude;

/// What building a pipeline needs: the device, and the caller's optional pipeline cache
/// (`wgpu::PipelineCache`, which drivers use to skip recompiling across runs).
#[derive(Debug)]
pub(crate) struct Ctx {
    pub(crate) device: wgpu::Device,
    pub(crate) cache: Option<wgpu::PipelineCache>,
}

/// Compiles a pass's WGSL with the generated prelude in front. Modules, like pipelines, are
/// made on first use (held in a `OnceLock` by each pass), so settings that never need a pass
/// never compile it.
pub(crate) fn shader(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(Cow::Owned(with_prelude(source))),
    })
}

/// Compiles a fragment pass's WGSL: the prelude, `source`, then the full-screen triangle's
/// vertex stage (`fullscreen.wgsl`, entry point `fullscreen`).
pub(crate) fn fullscreen_shader(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    shader(
        device,
        label,
        &format!("{source}{}", include_str!("fullscreen.wgsl")),
    )
}

/// A render pipeline that draws the full-screen triangle of `module` (built by
/// [`fullscreen_shader`]) with fragment entry point `entry_point` (override `constants`) into
/// `targets`, no blending, with explicit bind-group `layouts`.
pub(crate) fn fullscreen_pipeline(
    ctx: &Ctx,
    label: &str,
    layouts: &[&wgpu::BindGroupLayout],
    module: &wgpu::ShaderModule,
    entry_point: &str,
    constants: &[(&str, f64)],
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let device = &ctx.device;
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(|&l| Some(l)).collect();
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("fullscreen"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry_point),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            targets,
        }),
        multiview_mask: None,
        cache: ctx.cache.as_ref(),
    })
}

/// A colour target of `format` that a fragment pass writes the red channel of (R8Unorm
/// visibility), or all channels (`write_mask: ALL`).
pub(crate) fn color_target(
    format: wgpu::TextureFormat,
    write_mask: wgpu::ColorWrites,
) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask,
    })
}

/// A colour attachment that clears `view` to `clear` and stores what the pass draws.
pub(crate) fn attachment(
    view: &wgpu::TextureView,
    clear: wgpu::Color,
) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(clear),
            store: wgpu::StoreOp::Store,
        },
    })
}

/// A bind group that binds `resources` at bindings 0, 1, … in order (the order of the
/// shader's `@binding`s).
pub(crate) fn bind_group<const N: usize>(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: [wgpu::BindingResource<'_>; N],
) -> wgpu::BindGroup {
    let mut binding = 0;
    bind_group_at(
        device,
        label,
        layout,
        resources.map(|resource| {
            binding += 1;
            (binding - 1, resource)
        }),
    )
}

/// A bind group that binds each resource at its binding (for entry points of one module
/// that use some of its bindings).
pub(crate) fn bind_group_at<const N: usize>(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: [(u32, wgpu::BindingResource<'_>); N],
) -> wgpu::BindGroup {
    let entries = resources.map(|(binding, resource)| wgpu::BindGroupEntry { binding, resource });
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A uniform-buffer entry of a bind-group layout. The per-encode uniforms ([`sao::SaoUniforms`],
/// the temporal ones) are `dynamic`: each view of a pass has its own slot of one buffer, picked
/// by the offset given to `set_bind_group`, so several encodes can share one submit.
pub(crate) fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    size: u64,
    dynamic: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(size),
        },
        count: None,
    }
}

/// One `size`-byte slot at the start of `buffer`, for a dynamic-offset uniform binding (the
/// offset given to `set_bind_group` moves it to a view's slot).
pub(crate) fn uniform_slot(buffer: &wgpu::Buffer, size: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: NonZeroU64::new(size),
    })
}

/// A sampled (textureLoad only) 2D texture entry.
pub(crate) fn texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    sample_type: wgpu::TextureSampleType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// A write-only 2D storage-texture entry for a compute shader.
pub(crate) fn storage_entry(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        count: None,
    }
}

/// A compute pipeline with an explicit one-group layout.
pub(crate) fn compute_pipeline(
    ctx: &Ctx,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    module: &wgpu::ShaderModule,
    entry_point: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let device = &ctx.device;
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        module,
        entry_point: Some(entry_point),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: ctx.cache.as_ref(),
    })
}

/// Workgroups needed to cover `n` items, WORKGROUP_SIZE per workgroup along one axis.
pub(crate) fn groups(n: u32) -> u32 {
    n.div_ceil(WORKGROUP_SIZE)
}
