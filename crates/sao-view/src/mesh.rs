//! The scene's triangles as one GPU vertex buffer: per vertex its world position and its
//! triangle's face normal (flat shading, as the ray tracer sees the geometry).

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};

/// One vertex: world position and face normal.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World position.
    pub position: [f32; 3],
    /// Unit face normal (either side; the raster pass turns it toward the camera).
    pub normal: [f32; 3],
}

const _: () = assert!(std::mem::size_of::<Vertex>() == 24);

/// The vertex layout of [`Vertex`] (locations 0 and 1).
pub const VERTEX_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<Vertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
};

/// A scene's vertex buffer, three vertices a triangle.
#[derive(Debug)]
pub struct GpuMesh {
    buffer: wgpu::Buffer,
    vertices: u32,
}

impl GpuMesh {
    /// Uploads `scene`'s triangles; degenerate triangles keep a zero normal (they cover no
    /// pixel). [`Error::EmptyScene`] when there is nothing to draw.
    pub fn new(device: &wgpu::Device, scene: &sao_scene::Scene) -> Result<GpuMesh> {
        let triangles = scene.triangles();
        if triangles.is_empty() {
            return Err(Error::EmptyScene);
        }
        let mut vertices = Vec::with_capacity(3 * triangles.len());
        for t in triangles {
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero().to_array();
            for p in t {
                vertices.push(Vertex {
                    position: p.to_array(),
                    normal: n,
                });
            }
        }
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sao_view.mesh"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        Ok(GpuMesh {
            buffer,
            vertices: vertices.len() as u32,
        })
    }

    /// The vertex buffer.
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }

    /// Vertices to draw.
    pub fn vertex_count(&self) -> u32 {
        self.vertices
    }
}
