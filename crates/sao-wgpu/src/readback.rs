//! Reading textures back to the CPU: copies padded to wgpu's 256-byte row alignment, one
//! wait for any number of textures, rows returned tightly packed.

use std::sync::mpsc;

use crate::error::{Error, Result};

#[derive(Debug)]
struct Pending {
    buffer: wgpu::Buffer,
    row_bytes: u32,
    padded_row_bytes: u32,
    rows: u32,
}

/// A batch of texture-to-buffer copies recorded into one encoder and read after one submit.
///
/// ```no_run
/// # fn f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> sao_wgpu::Result<()> {
/// let mut readback = sao_wgpu::Readback::new();
/// let mut encoder = device.create_command_encoder(&Default::default());
/// let index = readback.copy(device, &mut encoder, texture, 0)?;
/// queue.submit([encoder.finish()]);
/// let bytes: Vec<Vec<u8>> = readback.finish(device)?;
/// let texels = &bytes[index]; // row-major, no padding
/// # Ok(()) }
/// ```
#[derive(Debug, Default)]
pub struct Readback {
    pending: Vec<Pending>,
}

impl Readback {
    /// An empty batch.
    pub fn new() -> Readback {
        Readback::default()
    }

    /// Records a copy of mip `mip_level` of a single-sampled 2D `texture` (a colour format,
    /// or the depth aspect of `Depth32Float`) and returns its index in
    /// [`Readback::finish`]'s result. The texture needs `COPY_SRC` usage.
    pub fn copy(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        mip_level: u32,
    ) -> Result<usize> {
        let format = texture.format();
        let aspect = if format.is_depth_stencil_format() {
            wgpu::TextureAspect::DepthOnly
        } else {
            wgpu::TextureAspect::All
        };
        let texel_bytes = format
            .block_copy_size(Some(aspect))
            .filter(|_| format.block_dimensions() == (1, 1))
            .ok_or_else(|| Error::Unsupported {
                limit: "readback texture format",
                required: "an uncompressed format with a copyable aspect".into(),
                available: format!("{format:?}"),
            })?;
        let size = texture.size().mip_level_size(mip_level, texture.dimension());
        let row_bytes = size.width * texel_bytes;
        let padded_row_bytes = row_bytes.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.readback"),
            size: padded_row_bytes as u64 * size.height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level,
                origin: wgpu::Origin3d::ZERO,
                aspect,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row_bytes),
                    rows_per_image: Some(size.height),
                },
            },
            wgpu::Extent3d {
                width: size.width,
                height: size.height,
                depth_or_array_layers: 1,
            },
        );
        self.pending.push(Pending {
            buffer,
            row_bytes,
            padded_row_bytes,
            rows: size.height,
        });
        Ok(self.pending.len() - 1)
    }

    /// Waits for the submitted copies and returns each texture's bytes, tightly packed, in
    /// the order of [`Readback::copy`].
    pub fn finish(self, device: &wgpu::Device) -> Result<Vec<Vec<u8>>> {
        let (send, receive) = mpsc::channel();
        for (i, p) in self.pending.iter().enumerate() {
            let send = send.clone();
            p.buffer.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = send.send((i, r));
            });
        }
        drop(send);
        device.poll(wgpu::PollType::wait_indefinitely())?;
        for _ in 0..self.pending.len() {
            let (_, result) = receive
                .recv()
                .map_err(|_| Error::DeviceLost("readback never completed".into()))?;
            result?;
        }
        self.pending
            .iter()
            .map(|p| {
                let view = p
                    .buffer
                    .get_mapped_range(..)
                    .map_err(|e| Error::Validation(e.to_string()))?;
                let mut out = Vec::with_capacity(p.row_bytes as usize * p.rows as usize);
                for row in view.chunks_exact(p.padded_row_bytes as usize) {
                    out.extend_from_slice(&row[..p.row_bytes as usize]);
                }
                drop(view);
                p.buffer.unmap();
                Ok(out)
            })
            .collect()
    }
}

/// Reads mip `mip_level` of `texture` back (one submit and one wait): tightly packed rows.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    mip_level: u32,
) -> Result<Vec<u8>> {
    let mut readback = Readback::new();
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("sao.readback"),
    });
    readback.copy(device, &mut encoder, texture, mip_level)?;
    queue.submit([encoder.finish()]);
    Ok(readback.finish(device)?.remove(0))
}
