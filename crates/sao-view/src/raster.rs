//! The depth pre-pass: the scene rasterised into `Depth32Float` (less-than for a standard
//! projection, greater-than and cleared to 0 for reversed-Z, as the projection says) and the
//! camera-facing world normals into [`NORMAL_FORMAT`], for the shading pass.

use glam::DMat4;
use sao::Projection;
use wgpu::util::DeviceExt;

use crate::mesh::{GpuMesh, VERTEX_LAYOUT};

/// The depth format SAO reads.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// World-space normal (xyz) and coverage (w: 1 geometry, 0 background).
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

const SOURCE: &str = include_str!("raster.wgsl");

/// The `Camera` uniform of `raster.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CameraUniform {
    view_proj: [f32; 16],
    eye: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<CameraUniform>() == 80);

/// The pre-pass pipelines (one per depth comparison) and its camera uniform.
#[derive(Debug)]
pub struct RasterPass {
    /// `[standard (Less), reversed (Greater)]`.
    pipelines: [wgpu::RenderPipeline; 2],
    camera: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl RasterPass {
    /// Builds the pipelines for `device`.
    pub fn new(device: &wgpu::Device) -> RasterPass {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sao_view.raster"),
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao_view.raster"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sao_view.raster"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |compare| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("sao_view.raster"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &[Some(VERTEX_LAYOUT)],
                },
                // No culling: scene files do not agree on winding.
                primitive: Default::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
                    targets: &[Some(NORMAL_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipelines = [
            pipeline(wgpu::CompareFunction::Less),
            pipeline(wgpu::CompareFunction::Greater),
        ];
        let camera = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sao_view.camera"),
            contents: bytemuck::bytes_of(&CameraUniform {
                view_proj: [0.0; 16],
                eye: [0.0; 4],
            }),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sao_view.raster"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: camera.as_entire_binding(),
            }],
        });
        RasterPass {
            pipelines,
            camera,
            group,
        }
    }

    /// Records the pre-pass of `mesh` seen through `view` (world to view, rigid) and
    /// `projection` into `depth` and `normals`.
    pub fn record(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        mesh: &GpuMesh,
        (view, projection): (&DMat4, &Projection),
        (depth, normals): (&wgpu::TextureView, &wgpu::TextureView),
    ) {
        let view_proj = (projection.matrix() * *view).as_mat4();
        let eye = view.inverse().w_axis.truncate().as_vec3();
        let uniform = CameraUniform {
            view_proj: view_proj.to_cols_array(),
            eye: [eye.x, eye.y, eye.z, 1.0],
        };
        queue.write_buffer(&self.camera, 0, bytemuck::bytes_of(&uniform));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sao_view.raster"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: normals,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(projection.clear_depth()),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipelines[projection.is_reversed() as usize]);
        pass.set_bind_group(0, &self.group, &[]);
        pass.set_vertex_buffer(0, mesh.buffer().slice(..));
        pass.draw(0..mesh.vertex_count(), 0..1);
    }
}
