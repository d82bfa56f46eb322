//! A headless frame, as an integration guide: render a few boxes with an ordinary wgpu render
//! pass (depth into `Depth32Float`), run [`SaoPass`] on that depth, and shade with the result:
//! `colour = direct + ambient · visibility`. Writes `wgpu_frame.png` (and the visibility as
//! `wgpu_frame_ao.png`) to the directory given as the first argument, or the current one.
//!
//! `WGPU_BACKEND=vulkan cargo run -p sao-wgpu --example wgpu_frame -- out/`
//!
//! This is one headless frame. For the frame loop — a window, resizes
//! (`SaoPass::resize`), settings changed live and temporal accumulation across frames — see
//! the viewer, `crates/sao-view` (`Viewer::render` and `Viewer::resize`), run as `sao view`.

use glam::Vec3;
use sao_wgpu::{read_texture, SaoPass, SaoPassDescriptor};
use wgpu::util::DeviceExt;

const W: u32 = 960;
const H: u32 = 540;

const SCENE_WGSL: &str = "
struct Out { @builtin(position) pos: vec4<f32>, @location(0) normal: vec3<f32>, @location(1) albedo: vec3<f32> }
@group(0) @binding(0) var<uniform> view_proj: mat4x4<f32>;
@vertex fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>, @location(2) c: vec3<f32>) -> Out {
    return Out(view_proj * vec4<f32>(p, 1.0), n, c);
}
struct Targets { @location(0) direct: vec4<f32>, @location(1) ambient: vec4<f32> }
@fragment fn fs(v: Out) -> Targets {
    let sun = max(dot(normalize(v.normal), normalize(vec3<f32>(0.4, 0.8, 0.3))), 0.0);
    return Targets(vec4<f32>(v.albedo * sun * 0.55, 1.0), vec4<f32>(v.albedo * 0.6, 1.0));
}";

const SHADE_WGSL: &str = "
@group(0) @binding(0) var direct: texture_2d<f32>;
@group(0) @binding(1) var ambient: texture_2d<f32>;
@group(0) @binding(2) var visibility: texture_2d<f32>;
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0, 0.0, 1.0);
}
@fragment fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let q = vec2<i32>(p.xy);
    let a = textureLoad(visibility, q, 0).r; // 1 = unoccluded
    return vec4<f32>(textureLoad(direct, q, 0).rgb + textureLoad(ambient, q, 0).rgb * a, 1.0);
}";

/// Vertices (position, normal, albedo) of an axis-aligned box's six faces.
fn push_box(v: &mut Vec<[f32; 9]>, min: Vec3, max: Vec3, albedo: Vec3) {
    for axis in 0..3 {
        for side in [0.0f32, 1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = if side == 0.0 { -1.0 } else { 1.0 };
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = min;
                p[axis] = if side == 0.0 { min[axis] } else { max[axis] };
                p[u] = if a == 0.0 { min[u] } else { max[u] };
                p[w] = if b == 0.0 { min[w] } else { max[w] };
                [p.x, p.y, p.z, n.x, n.y, n.z, albedo.x, albedo.y, albedo.z]
            };
            // Two triangles; culling is off, so winding does not matter.
            for (a, b) in [(0., 0.), (1., 0.), (1., 1.), (0., 0.), (1., 1.), (0., 1.)] {
                v.push(corner(a, b));
            }
        }
    }
}

fn target(device: &wgpu::Device, format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    // 1. Device, as any wgpu application makes it (WGPU_BACKEND picks the backend).
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    println!("{}", sao_wgpu::describe_adapter(&adapter.get_info()));
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;

    // 2. The scene: a floor and three boxes, seen by a right-handed camera with wgpu's [0, 1]
    //    depth. SAO takes the same projection matrix the renderer uses.
    let mut vertices = Vec::new();
    push_box(
        &mut vertices,
        Vec3::new(-8.0, -0.1, -12.0),
        Vec3::new(8.0, 0.0, 4.0),
        Vec3::splat(0.8),
    );
    push_box(
        &mut vertices,
        Vec3::new(-2.2, 0.0, -3.0),
        Vec3::new(-0.8, 1.4, -1.6),
        Vec3::new(0.9, 0.4, 0.3),
    );
    push_box(
        &mut vertices,
        Vec3::new(0.2, 0.0, -2.0),
        Vec3::new(1.0, 0.8, -1.2),
        Vec3::new(0.3, 0.6, 0.9),
    );
    push_box(
        &mut vertices,
        Vec3::new(-0.6, 0.0, -6.0),
        Vec3::new(2.4, 2.6, -4.5),
        Vec3::new(0.5, 0.8, 0.4),
    );
    let projection =
        glam::camera::rh::proj::directx::perspective(50f32.to_radians(), W as f32 / H as f32, 0.1, 60.0);
    let view =
        glam::camera::rh::view::look_at_mat4(Vec3::new(1.5, 2.2, 3.5), Vec3::new(0.0, 0.6, -2.5), Vec3::Y);
    let sao_projection = sao::Projection::from_matrix(projection, sao::ClipDepth::ZeroToOne)?;

    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("boxes"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let camera = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("view_proj"),
        contents: bytemuck::bytes_of(&(projection * view).to_cols_array()),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    use wgpu::TextureUsages as U;
    let color = wgpu::TextureFormat::Rgba8Unorm;
    let direct = target(&device, color, U::RENDER_ATTACHMENT | U::TEXTURE_BINDING);
    let ambient = target(&device, color, U::RENDER_ATTACHMENT | U::TEXTURE_BINDING);
    // The depth buffer only needs TEXTURE_BINDING on top of what the renderer uses it for.
    let depth = target(
        &device,
        wgpu::TextureFormat::Depth32Float,
        U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
    );
    let frame = target(&device, color, U::RENDER_ATTACHMENT | U::COPY_SRC);
    let view_of = |t: &wgpu::Texture| t.create_view(&Default::default());
    let (direct_view, ambient_view, depth_view) = (view_of(&direct), view_of(&ambient), view_of(&depth));

    let scene = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("scene"),
        source: wgpu::ShaderSource::Wgsl(SCENE_WGSL.into()),
    });
    let scene_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("scene"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &scene,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 36,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &scene,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(color.into()), Some(color.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let scene_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &scene_pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: camera.as_entire_binding(),
        }],
    });

    // 3. SAO: created once for the device, the size and the settings.
    let mut sao = SaoPass::new(&device, &queue, SaoPassDescriptor::new(W, H, sao::Settings::pc()))?;

    let shade = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("shade"),
        source: wgpu::ShaderSource::Wgsl(SHADE_WGSL.into()),
    });
    let shade_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("shade"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &shade,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shade,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(color.into())],
        }),
        multiview_mask: None,
        cache: None,
    });

    // 4. One frame: scene → SAO → shading, in one encoder.
    let mut encoder = device.create_command_encoder(&Default::default());
    let attachment = |view| {
        Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })
    };
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[attachment(&direct_view), attachment(&ambient_view)],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&scene_pipeline);
        pass.set_bind_group(0, &scene_group, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.draw(0..vertices.len() as u32, 0..1);
    }
    let visibility = sao.encode(&mut encoder, &depth, &sao_projection)?;
    let shade_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &shade_pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&direct_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&ambient_view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&visibility),
            },
        ],
    });
    {
        let frame_view = view_of(&frame);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shade"),
            color_attachments: &[attachment(&frame_view)],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&shade_pipeline);
        pass.set_bind_group(0, &shade_group, &[]);
        pass.draw(0..3, 0..1);
    }
    queue.submit([encoder.finish()]);

    // 5. Read back and save.
    let rgba = read_texture(&device, &queue, &frame, 0)?;
    let ao = read_texture(&device, &queue, sao.targets().visibility(), 0)?;
    std::fs::create_dir_all(&out_dir)?;
    save_png(&out_dir.join("wgpu_frame.png"), &rgba, png::ColorType::Rgba)?;
    save_png(&out_dir.join("wgpu_frame_ao.png"), &ao, png::ColorType::Grayscale)?;
    let mean = ao.iter().map(|&v| v as f64).sum::<f64>() / ao.len() as f64 / 255.0;
    println!(
        "wrote {}/wgpu_frame.png and wgpu_frame_ao.png (mean visibility {mean:.3})",
        out_dir.display()
    );
    Ok(())
}

fn save_png(
    path: &std::path::Path,
    data: &[u8],
    color: png::ColorType,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(std::fs::File::create(path)?), W, H);
    encoder.set_color(color);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(data)?;
    Ok(())
}
