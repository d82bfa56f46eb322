//! The viewer's window: winit, a wgpu surface, [`Viewer`] drawing the 3D view, a blit of it
//! to the surface and an egui side panel with every SAO setting on top.
//!
//! Input: left drag orbits (or, in fly mode, looks around), right drag pans, the wheel zooms,
//! Tab switches orbit and fly, W/A/S/D/Q/E fly, F12 or P writes a screenshot of the 3D view
//! (without the panel) into the working directory, Esc quits. With [`WindowOptions::frames`]
//! the window renders that many frames, writes [`WindowOptions::screenshot`] and closes: the
//! headless run of `sao view --frames N --screenshot FILE` under Xvfb.

use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use sao::{Estimator, Falloff, Preset, Settings};
use sao_scene::{Camera, Scene};
use sao_wgpu::GpuSao;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::controls::{CameraControls, ControlMode};
use crate::shade::{fullscreen_pipeline, ViewMode};
use crate::viewer::{FrameTimes, Viewer, VIEW_FORMAT};

/// What the window shows and how it starts.
#[derive(Debug)]
pub struct WindowOptions {
    /// The scene.
    pub scene: Scene,
    /// The start camera.
    pub camera: Camera,
    /// Inner size of the window in physical pixels.
    pub size: (u32, u32),
    /// SAO's settings at the start.
    pub settings: Settings,
    /// The view mode at the start.
    pub mode: ViewMode,
    /// Linear depth (metres) that the depth mode shows as mid grey.
    pub depth_scale: f32,
    /// Render this many frames, write `screenshot` and close; `None`: run until closed.
    pub frames: Option<u32>,
    /// Where the last of `frames` frames goes (PNG, the 3D view only).
    pub screenshot: Option<PathBuf>,
}

/// What a window run measured: the frames' times and the adapter.
#[derive(Debug, Clone, Default)]
pub struct WindowReport {
    /// Every frame's times, in order.
    pub frames: Vec<FrameTimes>,
    /// The adapter, as `sao_wgpu::describe_adapter` says it.
    pub adapter: String,
}

/// Why the window could not run.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// No display to open a window on (no X11 or Wayland server).
    #[error("cannot open a window: {0}")]
    NoDisplay(String),
    /// The GPU could not draw to the window.
    #[error("the GPU cannot draw to the window: {0}")]
    Surface(String),
    /// The frame loop failed.
    #[error(transparent)]
    Viewer(#[from] crate::Error),
    /// The screenshot could not be written.
    #[error("writing {path}: {message}")]
    Screenshot {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Opens the window and runs it until it is closed (or `options.frames` are done).
pub fn run_window(options: WindowOptions) -> Result<WindowReport, WindowError> {
    let event_loop = EventLoop::new().map_err(|e| WindowError::NoDisplay(e.to_string()))?;
    let display = event_loop.owned_display_handle();
    let mut app = App {
        options,
        display: Some(Box::new(display)),
        running: None,
        error: None,
        report: WindowReport::default(),
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| WindowError::NoDisplay(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(app.report),
    }
}

/// Writes an RGBA8 view as an RGB PNG, atomically (sao-scene's writer).
fn write_png(path: &std::path::Path, (w, h): (u32, u32), rgba: &[u8]) -> Result<(), WindowError> {
    let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    sao_scene::formats::write_rgb8_png(path, w, h, &rgb).map_err(|e| WindowError::Screenshot {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

struct App {
    options: WindowOptions,
    display: Option<Box<winit::event_loop::OwnedDisplayHandle>>,
    running: Option<Running>,
    error: Option<WindowError>,
    report: WindowReport,
}

/// Everything that exists while the window is open.
struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    viewer: Viewer,
    blit: Blit,
    egui: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    controls: CameraControls,
    panel: Panel,
    keys: HashSet<KeyCode>,
    buttons: HashSet<MouseButton>,
    cursor: Option<(f64, f64)>,
    last: Instant,
    history: Vec<f64>,
    screenshots: u32,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, error: WindowError) {
        self.error.get_or_insert(error);
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Running, WindowError> {
        let (w, h) = self.options.size;
        let attributes = Window::default_attributes()
            .with_title("sao view")
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| WindowError::NoDisplay(e.to_string()))?,
        );
        let display = self.display.take().expect("opened once");
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
            display,
        ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| WindowError::Surface(e.to_string()))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| WindowError::Surface(format!("no adapter for the window: {e}")))?;
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sao_view"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| WindowError::Surface(e.to_string()))?;
        let caps = surface.get_capabilities(&adapter);
        // The view holds display values already (the shaded mode encodes sRGB itself), so a
        // linear surface format keeps them as they are.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| WindowError::Surface("the surface offers no format".into()))?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&device, &config);
        let gpu = GpuSao::from_device(device, queue, adapter.get_info()).map_err(crate::Error::from)?;
        self.report.adapter = gpu.describe_adapter();
        let blit = Blit::new(gpu.device(), format);
        let egui_renderer =
            egui_wgpu::Renderer::new(gpu.device(), format, egui_wgpu::RendererOptions::default());
        // A run of `frames` keeps the size asked for, whatever the window manager gives the
        // window, so that its screenshot is exactly that size.
        let view_size = match self.options.frames {
            Some(_) => self.options.size,
            None => (config.width, config.height),
        };
        let viewer = Viewer::new(
            gpu,
            &self.options.scene,
            view_size,
            self.options.settings,
            self.options.depth_scale,
        )?;
        let mut viewer = viewer;
        viewer.set_mode(self.options.mode);
        let egui = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        Ok(Running {
            blit,
            egui,
            egui_state,
            egui_renderer,
            controls: CameraControls::new(self.options.camera),
            panel: Panel::new(self.options.settings),
            keys: HashSet::new(),
            buttons: HashSet::new(),
            cursor: None,
            last: Instant::now(),
            history: Vec::new(),
            screenshots: 0,
            window,
            surface,
            config,
            viewer,
        })
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() || self.error.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(r) => {
                r.window.request_redraw();
                self.running = Some(r);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else { return };
        let response = r.egui_state.on_window_event(&r.window, &event);
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) if size.width > 0 && size.height > 0 => {
                r.config.width = size.width;
                r.config.height = size.height;
                r.surface.configure(r.viewer.gpu().device(), &r.config);
                if self.options.frames.is_none() {
                    if let Err(e) = r.viewer.resize(size.width, size.height) {
                        self.fail(event_loop, e.into());
                    }
                }
            }
            WindowEvent::KeyboardInput { event, .. } if !response.consumed => {
                let PhysicalKey::Code(code) = event.physical_key else {
                    return;
                };
                match event.state {
                    ElementState::Pressed => {
                        if !event.repeat {
                            match code {
                                KeyCode::Escape => event_loop.exit(),
                                KeyCode::Tab => r.controls.toggle_mode(),
                                KeyCode::F12 | KeyCode::KeyP => {
                                    r.screenshots += 1;
                                    let path = PathBuf::from(format!("sao-view-{}.png", r.screenshots));
                                    let result = r
                                        .viewer
                                        .read_view()
                                        .map_err(WindowError::from)
                                        .and_then(|rgba| write_png(&path, r.viewer.size(), &rgba));
                                    match result {
                                        Ok(()) => println!("wrote {}", path.display()),
                                        Err(e) => eprintln!("sao view: {e}"),
                                    }
                                }
                                _ => {}
                            }
                        }
                        r.keys.insert(code);
                    }
                    ElementState::Released => {
                        r.keys.remove(&code);
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } => match state {
                ElementState::Pressed if !response.consumed => {
                    r.buttons.insert(button);
                }
                ElementState::Released => {
                    r.buttons.remove(&button);
                }
                _ => {}
            },
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let Some((px, py)) = r.cursor {
                    let (dx, dy) = (x - px, y - py);
                    if r.buttons.contains(&MouseButton::Left) {
                        r.controls.drag(dx, dy);
                    } else if r.buttons.contains(&MouseButton::Right) {
                        r.controls.pan(dx, dy, r.config.height);
                    }
                }
                r.cursor = Some((x, y));
            }
            WindowEvent::MouseWheel { delta, .. } if !response.consumed => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                r.controls.zoom(steps);
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(r) = &self.running {
            r.window.request_redraw();
        }
    }
}

impl App {
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), WindowError> {
        let Some(r) = self.running.as_mut() else {
            return Ok(());
        };
        let now = Instant::now();
        let dt = (now - r.last).as_secs_f64().min(0.1);
        r.last = now;
        if r.controls.mode() == ControlMode::Fly {
            let speed = 2.0 * r.viewer.settings().radius as f64 * dt * 2.0;
            let axis = |plus: KeyCode, minus: KeyCode| {
                (r.keys.contains(&plus) as i32 - r.keys.contains(&minus) as i32) as f64 * speed
            };
            let (f, s, u) = (
                axis(KeyCode::KeyW, KeyCode::KeyS),
                axis(KeyCode::KeyD, KeyCode::KeyA),
                axis(KeyCode::KeyE, KeyCode::KeyQ),
            );
            r.controls.fly(f, s, u);
        }
        let (w, h) = r.viewer.size();
        let view = r
            .controls
            .camera()
            .view(w, h)
            .map_err(|e| WindowError::Surface(e.to_string()))?;
        let times = r.viewer.render(&view)?;
        r.history.push(times.frame_ms);
        if r.history.len() > 240 {
            r.history.remove(0);
        }
        self.report.frames.push(times);

        // The panel.
        let input = r.egui_state.take_egui_input(&r.window);
        let adapter = self.report.adapter.clone();
        let mut settings = *r.viewer.settings();
        let mut mode = r.viewer.mode();
        let output = r.egui.run_ui(input, |ui| {
            r.panel.show(
                ui,
                &mut settings,
                &mut mode,
                &times,
                &r.history,
                &adapter,
                r.controls.mode(),
            );
        });
        r.egui_state
            .handle_platform_output(&r.window, output.platform_output);
        if settings != *r.viewer.settings() {
            match r.viewer.set_settings(settings) {
                Ok(()) => r.panel.error = None,
                Err(e) => r.panel.error = Some(e.to_string()),
            }
        }
        r.viewer.set_mode(mode);
        let jobs = r.egui.tessellate(output.shapes, output.pixels_per_point);
        // egui's texture changes, applied (and so drained: a TexturesDelta must not be dropped
        // unapplied) before anything can skip the frame; frees wait for the submit.
        let device = r.viewer.gpu().device().clone();
        let queue = r.viewer.gpu().queue().clone();
        let mut textures = output.textures_delta;
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                r.egui_renderer.update_texture(&device, &queue, id, delta);
            }
        }
        let free: Vec<egui::TextureId> = textures.free.drain().collect();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [r.config.width, r.config.height],
            pixels_per_point: output.pixels_per_point,
        };

        let frame = match r.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => {
                // Outdated or lost: reconfigure and draw the next frame.
                log_surface(&other);
                r.surface.configure(r.viewer.gpu().device(), &r.config);
                for id in &free {
                    r.egui_renderer.free_texture(id);
                }
                return Ok(());
            }
        };
        let target = frame.texture.create_view(&Default::default());

        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("sao_view.window"),
        });
        let extra = r
            .egui_renderer
            .update_buffers(&device, &queue, &mut encoder, &jobs, &screen);
        {
            let group = r.blit.bind_group(&device, r.viewer.view_texture());
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("sao_view.window"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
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
                })
                .forget_lifetime();
            r.blit.record(&mut pass, &group);
            r.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        queue.present(frame);
        for id in &free {
            r.egui_renderer.free_texture(id);
        }

        if let Some(frames) = self.options.frames {
            if self.report.frames.len() as u32 >= frames {
                if let Some(path) = &self.options.screenshot {
                    let rgba = r.viewer.read_view()?;
                    write_png(path, r.viewer.size(), &rgba)?;
                }
                event_loop.exit();
            }
        }
        Ok(())
    }
}

fn log_surface(status: &wgpu::CurrentSurfaceTexture) {
    eprintln!("sao view: surface {status:?}; reconfiguring");
}

/// The side panel's state: the last settings error, the preset chosen.
struct Panel {
    error: Option<String>,
    preset: Preset,
}

impl Panel {
    fn new(settings: Settings) -> Panel {
        let preset = if settings.estimator == Estimator::Horizon {
            Preset::Accurate
        } else {
            Preset::Pc
        };
        Panel { error: None, preset }
    }

    /// Every setting as a widget; edits `settings` and `mode` in place.
    #[allow(clippy::too_many_arguments)]
    fn show(
        &mut self,
        ui: &mut egui::Ui,
        settings: &mut Settings,
        mode: &mut ViewMode,
        times: &FrameTimes,
        history: &[f64],
        adapter: &str,
        control: ControlMode,
    ) {
        egui::Panel::left("sao_view.panel").show(ui, |ui| {
            ui.heading("SAO");
            let before = self.preset;
            egui::ComboBox::from_label("preset")
                .selected_text(preset_name(self.preset))
                .show_ui(ui, |ui| {
                    for p in [
                        Preset::Console,
                        Preset::Pc,
                        Preset::High,
                        Preset::Future,
                        Preset::Accurate,
                    ] {
                        ui.selectable_value(&mut self.preset, p, preset_name(p));
                    }
                });
            if self.preset != before {
                *settings = Settings {
                    radius: settings.radius,
                    key_far_z: settings.key_far_z,
                    guard_band: settings.guard_band,
                    temporal: settings.temporal,
                    half_resolution: settings.half_resolution,
                    ..Settings::from_preset(self.preset)
                };
            }
            ui.add(
                egui::Slider::new(&mut settings.radius, 0.01..=20.0)
                    .logarithmic(true)
                    .text("radius m"),
            );
            ui.add(egui::Slider::new(&mut settings.bias, 0.0..=0.1).text("bias m"));
            ui.add(egui::Slider::new(&mut settings.intensity, 0.0..=4.0).text("intensity"));
            let horizon = settings.estimator == Estimator::Horizon;
            if horizon {
                ui.add(egui::Slider::new(&mut settings.slices, 1..=4).text("slices"));
                let step = 2 * settings.slices;
                let mut steps = (settings.samples / step).max(1);
                ui.add(egui::Slider::new(&mut steps, 1..=99 / step).text("taps per arm"));
                settings.samples = steps * step;
                ui.add(egui::Slider::new(&mut settings.horizon_falloff, 0.0..=0.99).text("falloff start"));
                ui.add(egui::Slider::new(&mut settings.horizon_reach, 1.0..=2.0).text("reach"));
            } else {
                ui.add(egui::Slider::new(&mut settings.samples, 1..=99).text("samples"));
                ui.horizontal(|ui| {
                    ui.label("falloff");
                    for f in Falloff::ALL {
                        ui.selectable_value(&mut settings.falloff, f, format!("{f:?}"));
                    }
                });
            }
            ui.add(egui::Slider::new(&mut settings.blur_radius, 0..=6).text("blur radius"));
            ui.add(egui::Slider::new(&mut settings.blur_stride, 1..=8).text("blur stride"));
            ui.add(egui::Slider::new(&mut settings.sharpness, 0.0..=4.0).text("sharpness"));
            let mut key_far = -settings.key_far_z;
            ui.add(
                egui::Slider::new(&mut key_far, 1.0..=1000.0)
                    .logarithmic(true)
                    .text("key far m"),
            );
            settings.key_far_z = -key_far;
            ui.add(egui::Slider::new(&mut settings.guard_band, 0..=64).text("guard band px"));
            ui.checkbox(&mut settings.use_mip, "z pyramid (mips)");
            ui.checkbox(&mut settings.quad_filter, "quad filter");
            ui.checkbox(&mut settings.temporal, "temporal accumulation")
                .on_hover_text("each frame turns the spiral and blends into the reprojected history");
            if settings.temporal {
                ui.add(
                    egui::Slider::new(&mut settings.temporal_floor, 0.02..=1.0).text("new frame's weight ≥"),
                );
            }
            ui.checkbox(&mut settings.half_resolution, "half resolution")
                .on_hover_text("obscurance and blur at half size, then a depth-aware upsample");
            if let Some(e) = &self.error {
                ui.colored_label(egui::Color32::LIGHT_RED, e);
            }
            ui.separator();
            egui::ComboBox::from_label("view")
                .selected_text(mode.name())
                .show_ui(ui, |ui| {
                    for m in ViewMode::ALL {
                        ui.selectable_value(mode, m, m.name());
                    }
                });
            ui.separator();
            ui.label(format!("frame {:.2} ms (submit to done)", times.frame_ms));
            if let Some(t) = times.sao {
                let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
                ui.label(format!(
                    "csz {:.2} · pyramid {:.2} · AO {:.2} · blur {:.2} + {:.2} ms",
                    ms(t.csz),
                    ms(t.pyramid),
                    ms(t.obscurance),
                    ms(t.blur_h),
                    ms(t.blur_v)
                ));
                if settings.half_resolution || settings.temporal {
                    ui.label(format!(
                        "upsample {:.2} · temporal {:.2} ms",
                        ms(t.upsample),
                        ms(t.temporal)
                    ));
                }
            } else {
                ui.label("no timestamp queries on this adapter");
            }
            frame_graph(ui, history);
            ui.separator();
            ui.label(format!(
                "{} · Tab: {}",
                match control {
                    ControlMode::Orbit => "orbit (drag, right-drag pans, wheel)",
                    ControlMode::Fly => "fly (drag looks, WASD QE)",
                },
                match control {
                    ControlMode::Orbit => "fly",
                    ControlMode::Fly => "orbit",
                }
            ));
            ui.label("F12 / P: screenshot · Esc: quit");
            ui.small(adapter);
        });
    }
}

fn preset_name(p: Preset) -> &'static str {
    match p {
        Preset::Console => "console",
        Preset::Pc => "pc",
        Preset::High => "high",
        Preset::Future => "future",
        Preset::Accurate => "accurate",
        Preset::Custom { .. } => "custom",
    }
}

/// The last frames' times as a line, 0 at the bottom, the slowest at the top.
fn frame_graph(ui: &mut egui::Ui, history: &[f64]) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), 60.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(30));
    let top = history.iter().copied().fold(1.0, f64::max);
    let n = history.len().max(2) as f32;
    let points: Vec<egui::Pos2> = history
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            egui::pos2(
                rect.left() + rect.width() * i as f32 / (n - 1.0),
                rect.bottom() - rect.height() * (t / top) as f32,
            )
        })
        .collect();
    painter.add(egui::Shape::line(
        points,
        egui::Stroke::new(1.5, egui::Color32::LIGHT_GREEN),
    ));
    painter.text(
        rect.left_top(),
        egui::Align2::LEFT_TOP,
        format!("{top:.1} ms"),
        egui::FontId::monospace(10.0),
        egui::Color32::GRAY,
    );
}

/// Copies the view texture to the surface: a fullscreen triangle with textureLoad.
struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

const BLIT_WGSL: &str = "
@group(0) @binding(0) var view: texture_2d<f32>;
@fragment fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(view));
    return textureLoad(view, min(vec2<i32>(p.xy), size - 1), 0);
}";

impl Blit {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Blit {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao_view.blit"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let pipeline = fullscreen_pipeline(device, "sao_view.blit", BLIT_WGSL, &layout, format);
        debug_assert_eq!(VIEW_FORMAT, wgpu::TextureFormat::Rgba8Unorm);
        Blit { pipeline, layout }
    }

    fn bind_group(&self, device: &wgpu::Device, view: &wgpu::Texture) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sao_view.blit"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view.create_view(&Default::default())),
            }],
        })
    }

    fn record(&self, pass: &mut wgpu::RenderPass<'static>, group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}
