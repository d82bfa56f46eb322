//! The composing pass: the view in one of the [`ViewMode`]s, from the pre-pass's depth and
//! normals and SaoPass's visibility (blurred, or raw before the blur).

use sao::{Projection, ProjectionKind};

/// What the view shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ViewMode {
    /// Grey albedo lit by sky ambient × visibility and a sun (the sun's light too is dimmed
    /// by the visibility a little, so that contacts read as in `sao demo`'s shaded image).
    #[default]
    Shaded,
    /// SAO's visibility (1 = unoccluded) as grey, the bytes SaoPass wrote.
    Visibility,
    /// The raw visibility before the bilateral blur.
    Raw,
    /// Linear depth, white near the eye.
    Depth,
    /// World-space normals, n·½ + ½.
    Normals,
}

impl ViewMode {
    /// Every mode, in menu order.
    pub const ALL: [ViewMode; 5] = [
        ViewMode::Shaded,
        ViewMode::Visibility,
        ViewMode::Raw,
        ViewMode::Depth,
        ViewMode::Normals,
    ];

    /// The mode's name as `--mode` spells it.
    pub fn name(self) -> &'static str {
        match self {
            ViewMode::Shaded => "shaded",
            ViewMode::Visibility => "visibility",
            ViewMode::Raw => "raw",
            ViewMode::Depth => "depth",
            ViewMode::Normals => "normals",
        }
    }

    /// The mode of a name; `None` for an unknown one.
    pub fn from_name(name: &str) -> Option<ViewMode> {
        ViewMode::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Index as `shade.wgsl` takes it.
    pub fn index(self) -> u32 {
        self as u32
    }
}

const SOURCE: &str = include_str!("shade.wgsl");

/// A render pipeline that draws one fullscreen triangle (`fullscreen.wgsl`) with the fragment
/// stage `fs` of `fragment` into `format`, its inputs in bind group 0 of `layout`.
pub(crate) fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    fragment: &str,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let source = format!("{}\n{fragment}", include_str!("fullscreen.wgsl"));
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The `Shade` uniform of `shade.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct ShadeUniform {
    mode: u32,
    orthographic: u32,
    depth_scale: f32,
    _pad: f32,
    clip: [f32; 4],
    sun: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<ShadeUniform>() == 48);

/// The composing pipeline, its layout and uniform.
#[derive(Debug)]
pub struct ShadePass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniform: wgpu::Buffer,
}

impl ShadePass {
    /// Builds the pass for `device`, writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> ShadePass {
        let texture = |binding, sample_type| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao_view.shade"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture(1, wgpu::TextureSampleType::Depth),
                texture(2, float),
                texture(3, float),
                texture(4, float),
            ],
        });
        let pipeline = fullscreen_pipeline(device, "sao_view.shade", SOURCE, &layout, format);
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao_view.shade"),
            size: std::mem::size_of::<ShadeUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ShadePass {
            pipeline,
            layout,
            uniform,
        }
    }

    /// A bind group over the frame's images: the pre-pass's depth and normals, SaoPass's
    /// visibility and raw AO + key. Rebuilt when they are (on resize).
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        [depth, normals, visibility, raw]: [&wgpu::TextureView; 4],
    ) -> wgpu::BindGroup {
        let entry = |binding, view| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(view),
        };
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sao_view.shade"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                entry(1, depth),
                entry(2, normals),
                entry(3, visibility),
                entry(4, raw),
            ],
        })
    }

    /// Records the pass into `target` with `group` (from [`ShadePass::bind_group`]).
    pub fn record(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        (mode, projection, depth_scale): (ViewMode, &Projection, f32),
        group: &wgpu::BindGroup,
        target: &wgpu::TextureView,
    ) {
        let k = projection.clip_constants();
        let sun = glam::Vec3::new(0.4, 0.8, 0.3).normalize();
        let uniform = ShadeUniform {
            mode: mode.index(),
            orthographic: (projection.kind() == ProjectionKind::Orthographic) as u32,
            depth_scale,
            _pad: 0.0,
            clip: [k.c0 as f32, k.c1 as f32, k.c2 as f32, projection.clear_depth()],
            sun: [sun.x, sun.y, sun.z, 0.0],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sao_view.shade"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}
