//! [`Viewer`]: a scene on the GPU, SaoPass and the shading pass, and the targets of one size.

use std::time::Instant;

use sao::Settings;
use sao_scene::View;
use sao_wgpu::{read_texture, GpuSao, SaoFrame, SaoPass, SaoPassDescriptor};

use crate::error::{Error, Result};
use crate::mesh::GpuMesh;
use crate::raster::{RasterPass, DEPTH_FORMAT, NORMAL_FORMAT};
use crate::shade::{ShadePass, ViewMode};

/// The format of the view [`Viewer::render`] draws (sRGB-encoded by the shader for the shaded
/// mode; the grey modes hold their values as they are).
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Wall-clock times of one frame, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameTimes {
    /// Submit to done, the whole frame (pre-pass, SAO, shading).
    pub frame_ms: f64,
    /// SAO's passes from timestamp queries where the adapter has them.
    pub sao: Option<sao::PassTimings>,
}

/// What depends on the frame size: the pre-pass's targets, the view, the shading's bind group.
#[derive(Debug)]
struct Targets {
    size: (u32, u32),
    depth: wgpu::TextureView,
    normals: wgpu::TextureView,
    view: wgpu::Texture,
    view_view: wgpu::TextureView,
    /// Built at the first frame after a resize, and again whenever SaoPass's views change
    /// (new settings that switch half resolution or temporal accumulation rebuild its
    /// targets): the group and the visibility and raw views it binds.
    shade_group: Option<(wgpu::BindGroup, [wgpu::TextureView; 2])>,
}

impl Targets {
    fn new(device: &wgpu::Device, (width, height): (u32, u32)) -> Targets {
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        use wgpu::TextureUsages as U;
        let depth = texture(
            "sao_view.depth",
            DEPTH_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC,
        );
        let normals = texture(
            "sao_view.normals",
            NORMAL_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let view = texture(
            "sao_view.view",
            VIEW_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC,
        );
        let v = |t: &wgpu::Texture| t.create_view(&Default::default());
        Targets {
            size: (width, height),
            depth: v(&depth),
            normals: v(&normals),
            view_view: v(&view),
            view,
            shade_group: None,
        }
    }
}

/// A scene on the GPU with SAO: [`Viewer::render`] draws one frame of it into the viewer's own
/// texture ([`Viewer::view_texture`]), [`Viewer::read_view`] reads it back.
#[derive(Debug)]
pub struct Viewer {
    gpu: GpuSao,
    mesh: GpuMesh,
    raster: RasterPass,
    shade: ShadePass,
    sao: SaoPass,
    targets: Targets,
    mode: ViewMode,
    depth_scale: f32,
    /// Frames rendered: the frame index temporal accumulation turns the spiral by.
    frames: u32,
}

impl Viewer {
    /// Uploads `scene` to `gpu`'s device and builds the passes and the `width`×`height`
    /// targets. SAO runs with `settings`; the depth mode shows `depth_scale` metres as mid
    /// grey.
    pub fn new(
        gpu: GpuSao,
        scene: &sao_scene::Scene,
        (width, height): (u32, u32),
        settings: Settings,
        depth_scale: f32,
    ) -> Result<Viewer> {
        settings.validate()?;
        let device = gpu.device();
        sao_wgpu::check_device(device, width, height)?;
        let mesh = GpuMesh::new(device, scene)?;
        let raster = RasterPass::new(device);
        let shade = ShadePass::new(device, VIEW_FORMAT);
        let mut desc = SaoPassDescriptor::new(width, height, settings);
        // The overlay shows SAO's per-pass GPU times where the adapter can measure them.
        desc.timestamps = gpu.has_timestamps();
        let sao = SaoPass::with_pipelines(device, gpu.queue(), gpu.pipelines().clone(), desc)?;
        let targets = Targets::new(device, (width, height));
        Ok(Viewer {
            gpu,
            mesh,
            raster,
            shade,
            sao,
            targets,
            mode: ViewMode::default(),
            depth_scale,
            frames: 0,
        })
    }

    /// The GPU context (device, queue, adapter).
    pub fn gpu(&self) -> &GpuSao {
        &self.gpu
    }

    /// The frame size.
    pub fn size(&self) -> (u32, u32) {
        self.targets.size
    }

    /// The SAO settings in use.
    pub fn settings(&self) -> &Settings {
        self.sao.settings()
    }

    /// Replaces the SAO settings (validated; on error nothing changes), from the next frame on.
    /// With [`Settings::temporal`] the frames accumulate (each frame's view reprojects the
    /// history); a change of settings starts the history afresh.
    pub fn set_settings(&mut self, settings: Settings) -> Result<()> {
        Ok(self.sao.set_settings(settings)?)
    }

    /// What the view shows.
    pub fn mode(&self) -> ViewMode {
        self.mode
    }

    /// Shows `mode` from the next frame on.
    pub fn set_mode(&mut self, mode: ViewMode) {
        self.mode = mode;
    }

    /// Rebuilds what depends on the size (the targets, SaoPass's targets), nothing else.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if (width, height) == self.targets.size {
            return Ok(());
        }
        sao_wgpu::check_device(self.gpu.device(), width, height)?;
        self.sao.resize(width, height)?;
        self.targets = Targets::new(self.gpu.device(), (width, height));
        Ok(())
    }

    /// Draws one frame seen through `view` (of the viewer's size) and waits for it. SaoPass
    /// gets the frame's view matrix and number ([`SaoPass::encode_frame`]), so that with
    /// temporal accumulation a moving camera reprojects the earlier frames.
    pub fn render(&mut self, view: &View) -> Result<FrameTimes> {
        let (w, h) = self.targets.size;
        if (view.width, view.height) != (w, h) {
            return Err(Error::SizeMismatch {
                got_w: view.width,
                got_h: view.height,
                want_w: w,
                want_h: h,
            });
        }
        let device = self.gpu.device().clone();
        let queue = self.gpu.queue().clone();
        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("sao_view.frame"),
        });
        self.raster.record(
            &queue,
            &mut encoder,
            &self.mesh,
            (&view.view, &view.projection),
            (&self.targets.depth, &self.targets.normals),
        );
        let frame = SaoFrame::new(view.view.as_mat4(), self.frames);
        let visibility = self.sao.encode_frame(
            &mut encoder,
            self.targets.depth.texture(),
            &view.projection,
            &frame,
        )?;
        self.frames = self.frames.wrapping_add(1);
        let raw = self.sao.targets().raw_ao_key_view().clone();
        let views = [visibility, raw];
        if !matches!(&self.targets.shade_group, Some((_, bound)) if *bound == views) {
            let group = self.shade.bind_group(
                &device,
                [&self.targets.depth, &self.targets.normals, &views[0], &views[1]],
            );
            self.targets.shade_group = Some((group, views));
        }
        let group = &self.targets.shade_group.as_ref().expect("built above").0;
        self.shade.record(
            &queue,
            &mut encoder,
            (self.mode, &view.projection, self.depth_scale),
            group,
            &self.targets.view_view,
        );
        queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(sao_wgpu::Error::from(e)))?;
        let frame_ms = start.elapsed().as_secs_f64() * 1e3;
        let sao = self.sao.read_timings()?;
        Ok(FrameTimes { frame_ms, sao })
    }

    /// The texture the frames are drawn into ([`VIEW_FORMAT`], the viewer's size).
    pub fn view_texture(&self) -> &wgpu::Texture {
        &self.targets.view
    }

    /// The last frame's view, RGBA8, rows top to bottom, tightly packed.
    pub fn read_view(&self) -> Result<Vec<u8>> {
        Ok(read_texture(
            self.gpu.device(),
            self.gpu.queue(),
            &self.targets.view,
            0,
        )?)
    }

    /// The last frame's pre-pass depth (window depth, the projection's convention), row-major.
    pub fn read_depth(&self) -> Result<Vec<f32>> {
        let texture = self.targets.depth.texture();
        let bytes = read_texture(self.gpu.device(), self.gpu.queue(), texture, 0)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}
