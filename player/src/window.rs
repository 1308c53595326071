//! Window mode (winit 0.30): orbit / zoom / pan, R reset, T top view, V
//! the scanner views the file records then the default view again, P
//! screenshot, H half splats; the file streams in while frames are drawn. A
//! thin front end over the streaming viewer ([`Lod`]), like headless mode:
//! the same selection (budgets or `--level`), uploads, colours and draw.

use crate::headless::Offscreen;
use crate::lod::{DEFAULT_UPLOAD_BYTES_PER_FRAME, FileIndex, Lod, LodOptions};
use crate::render::{Globals, Renderer, Shared, Targets};
use crate::{Camera, Gpu, GpuOptions, PlayerError, Style, Warning, WindowError};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// The keys, printed once at start.
pub const KEYS_HELP: &str = "keys: drag orbit, right-drag or shift-drag pan, wheel zoom, \
R reset view, T top view, V scanner views (and back), C cycle colour, H half splats, P screenshot, Q/Esc quit";

/// Options of [`run_window_with`].
#[derive(Clone, Debug)]
pub struct WindowOptions {
    /// Initial inner width.
    pub width: u32,
    /// Initial inner height.
    pub height: u32,
    /// Initial camera in the local frame (`None`: `world_camera`; `R` returns to it).
    pub camera: Option<Camera>,
    /// Initial camera in world coordinates (empty: [`Camera::fit_box`]).
    pub world_camera: crate::camera::CameraSpec,
    /// Initial style (`H` toggles half splats).
    pub style: Style,
    /// The selection rule (budgets or `--level`), the budgets and the
    /// initial colour mode (`C` cycles).
    pub lod: LodOptions,
    /// Testing: after this many frames save a screenshot to the path and exit.
    pub screenshot_after_frames: Option<(u32, PathBuf)>,
    /// Called with each warning as it happens (a damaged node); warnings
    /// without a callback are returned when the window closes.
    pub on_warning: Option<fn(&Warning)>,
}

impl Default for WindowOptions {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 768,
            camera: None,
            world_camera: Default::default(),
            style: Style::default(),
            lod: LodOptions::default(),
            screenshot_after_frames: None,
            on_warning: None,
        }
    }
}

impl From<crate::RenderOptions> for WindowOptions {
    /// The window that shows what the options render headless (no screenshot; the
    /// warnings returned when it closes).
    fn from(o: crate::RenderOptions) -> Self {
        Self {
            width: o.width,
            height: o.height,
            camera: o.camera,
            world_camera: o.world_camera,
            style: o.style,
            lod: o.lod,
            ..Self::default()
        }
    }
}

/// Open a window showing `file` (see the module docs for the controls);
/// returns the warnings of the session when it closes.
pub fn run_window(file: &Path) -> Result<Vec<Warning>, PlayerError> {
    run_window_with(file, WindowOptions::default())
}

/// [`run_window`] with options.
pub fn run_window_with(file: &Path, opts: WindowOptions) -> Result<Vec<Warning>, PlayerError> {
    // Map, parse and validate before opening a window (once: the viewer keeps this index).
    let index = FileIndex::open(file)?;
    let aspect = opts.width as f32 / opts.height.max(1) as f32;
    opts.world_camera.resolve(&index, aspect)?;
    let event_loop = EventLoop::new().map_err(WindowError::NoDisplay)?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        path: file.to_path_buf(),
        index: Some(index),
        opts,
        state: None,
        error: None,
        warnings: Vec::new(),
    };
    event_loop
        .run_app(&mut app)
        .map_err(WindowError::EventLoop)?;
    if let Some(st) = &mut app.state {
        app.warnings.extend(st.lod.take_warnings());
    }
    match app.error {
        Some(e) => Err(e),
        None => Ok(app.warnings),
    }
}

struct App {
    path: PathBuf,
    index: Option<FileIndex>,
    opts: WindowOptions,
    state: Option<State>,
    error: Option<PlayerError>,
    warnings: Vec<Warning>,
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    shared: Arc<Shared>,
    renderer: Renderer,
    targets: Targets,
    lod: Lod,
    bounds: (glam::Vec3, glam::Vec3),
    up_axis: octasplat_format::UpAxis,
    camera: Camera,
    home: Camera,
    /// The default view, then one per scanner the file records (the V key).
    views: Vec<(String, Camera)>,
    /// The entry of `views` shown last.
    view: usize,
    style: Style,
    cursor: Option<(f64, f64)>,
    left: bool,
    right: bool,
    shift: bool,
    frames: u32,
    fps_frames: u32,
    fps_start: Instant,
    fps: f64,
    screenshot_requested: bool,
}

/// The views the V key cycles: the default view (the options' own camera
/// without its `--view scanner`), then the view from each scanner `index`
/// records (with the options' `--up` and `--fov`); and which of them `home` is.
fn views(
    index: &FileIndex,
    opts: &WindowOptions,
    home: Camera,
    aspect: f32,
) -> Result<(Vec<(String, Camera)>, usize), PlayerError> {
    let spec = opts.world_camera;
    let default = match (opts.camera, spec.scanner) {
        (Some(c), _) => c,
        (None, Some(_)) => crate::camera::CameraSpec {
            scanner: None,
            ..spec
        }
        .resolve(index, aspect)?,
        (None, None) => home,
    };
    let mut views = vec![("default view".to_string(), default)];
    for (i, s) in index.scanners.iter().flatten().enumerate() {
        let scanner = crate::camera::CameraSpec {
            scanner: Some(i),
            up: spec.up,
            fov_y_deg: spec.fov_y_deg,
            ..Default::default()
        };
        let name = format!("view scanner:{i} ({})", s.source);
        views.push((name, scanner.resolve(index, aspect)?));
    }
    let at = match (opts.camera, spec.scanner) {
        (None, Some(n)) => n + 1,
        _ => 0,
    };
    Ok((views, at))
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<State, PlayerError> {
        let name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let attrs = Window::default_attributes()
            .with_title(format!("octaplay — {name}"))
            .with_inner_size(winit::dpi::PhysicalSize::new(
                self.opts.width,
                self.opts.height,
            ));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(WindowError::Create)?,
        );
        let gpu_opts = GpuOptions::default();
        let instance = Gpu::instance(&gpu_opts);
        let surface = instance
            .create_surface(window.clone())
            .map_err(WindowError::Surface)?;
        let gpu = Gpu::with_instance(instance, gpu_opts, Some(&surface))?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or(WindowError::Unsupported)?;
        // The shader encodes sRGB itself: prefer a non-sRGB surface format.
        let caps = surface.get_capabilities(&gpu.adapter);
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        } else {
            config.view_formats.push(config.format.remove_srgb_suffix());
            config.format = config.format.remove_srgb_suffix();
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&gpu.device, &config);
        let shared = Arc::new(Shared::new(&gpu.device));
        let samples = if self.opts.style.msaa {
            gpu.msaa_samples(config.format)
        } else {
            1
        };
        let renderer = Renderer::new(&gpu.device, shared.clone(), config.format, samples);
        let targets = Targets::new(
            &gpu.device,
            config.width,
            config.height,
            config.format,
            samples,
        );
        let index = self.index.take().ok_or(PlayerError::NothingLoaded)?;
        let (bounds, up_axis) = (index.bounds, index.up_axis);
        let aspect = config.width as f32 / config.height as f32;
        let home = match self.opts.camera {
            Some(c) => c,
            None => self.opts.world_camera.resolve(&index, aspect)?,
        };
        let (views, view) = views(&index, &self.opts, home, aspect)?;
        let lod = Lod::with_index(&gpu, shared.clone(), index, self.opts.lod)?;
        eprintln!("octaplay: {} on {}", self.path.display(), gpu.describe());
        match lod.policy {
            crate::select::Policy::Level { level } => eprintln!(
                "octaplay: level {level} whole, {} MiB GPU memory",
                lod.vram >> 20
            ),
            crate::select::Policy::Budgets => eprintln!(
                "octaplay: budget {} splats, {} MiB GPU memory, refine above {} px",
                lod.budget,
                lod.vram >> 20,
                lod.sse_px
            ),
        }
        eprintln!("{KEYS_HELP}");
        Ok(State {
            window,
            surface,
            config,
            gpu,
            shared,
            renderer,
            targets,
            lod,
            bounds,
            up_axis,
            camera: home,
            home,
            views,
            view,
            style: self.opts.style,
            cursor: None,
            left: false,
            right: false,
            shift: false,
            frames: 0,
            fps_frames: 0,
            fps_start: Instant::now(),
            fps: 0.0,
            screenshot_requested: false,
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: PlayerError) {
        self.error = Some(e);
        event_loop.exit();
    }
}

impl State {
    fn globals(&self, aspect: f32) -> Globals {
        self.lod.globals(&self.camera, aspect, &self.style)
    }

    fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(&self.gpu.device, &self.config);
        self.targets = Targets::new(
            &self.gpu.device,
            w,
            h,
            self.config.format,
            self.renderer.samples,
        );
    }

    /// Select for the current view and upload what the loader has read.
    fn upload(&mut self) -> Result<(), PlayerError> {
        let aspect = self.config.width as f32 / self.config.height as f32;
        self.lod.select(&self.camera, aspect, self.config.height);
        self.lod
            .pump(&self.gpu, DEFAULT_UPLOAD_BYTES_PER_FRAME, false)?;
        Ok(())
    }

    /// Whether the image is complete: streaming converged.
    fn complete(&self) -> bool {
        self.lod.converged()
    }

    fn draw_content(&self, renderer: &Renderer, pass: &mut wgpu::RenderPass<'_>) {
        self.lod.draw(renderer, &self.gpu.device, pass);
    }

    fn draw(&mut self) -> Result<(), PlayerError> {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let aspect = self.config.width as f32 / self.config.height as f32;
        let globals = self.globals(aspect);
        self.gpu
            .queue
            .write_buffer(&self.shared.uniforms, 0, bytemuck::bytes_of(&globals));
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(self.config.format),
            ..Default::default()
        });
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = self
                .targets
                .begin_pass(&mut encoder, &view, self.style.background);
            self.draw_content(&self.renderer, &mut pass);
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        self.gpu.queue.present(frame);
        self.gpu.take_error()?;
        self.frames += 1;
        self.fps_frames += 1;
        let dt = self.fps_start.elapsed().as_secs_f64();
        if dt >= 0.5 || self.frames == 1 {
            self.fps = f64::from(self.fps_frames) / dt.max(1e-9);
            self.fps_frames = 0;
            self.fps_start = Instant::now();
            self.window.set_title(&format!(
                "octaplay — {:.0} fps — {} / {} splats{}",
                self.fps,
                self.lod.stats().drawn_splats,
                self.lod.budget,
                if self.style.half_splats {
                    " — half"
                } else {
                    ""
                },
            ));
        }
        Ok(())
    }

    /// Render the current view offscreen at window size (the headless
    /// path) and write a PNG.
    fn screenshot(&mut self, out: &Path) -> Result<(), PlayerError> {
        let (w, h) = (self.config.width, self.config.height);
        let mut offscreen = Offscreen::new(&self.gpu, w, h);
        let globals = self.globals(w as f32 / h as f32);
        let style = self.style;
        let image = offscreen.frame(&self.gpu, &self.shared, &style, &globals, |r, pass| {
            self.draw_content(r, pass)
        })?;
        image.save_png(out)?;
        crate::print_line(&out.display().to_string());
        Ok(())
    }

    fn key(&mut self, code: KeyCode) -> Result<(), PlayerError> {
        match code {
            KeyCode::KeyR => self.camera = self.home,
            KeyCode::KeyT => {
                let aspect = self.config.width as f32 / self.config.height.max(1) as f32;
                self.camera = Camera::top(self.bounds.0, self.bounds.1, aspect, self.up_axis);
            }
            KeyCode::KeyC => {
                let l = &mut self.lod;
                l.color_mode = l.color_mode.next();
                eprintln!("octaplay: colour {}", l.color_mode.name());
            }
            KeyCode::KeyV if self.views.len() < 2 => {
                eprintln!("octaplay: the file records no scanner position (V has nothing to show)");
            }
            KeyCode::KeyV => {
                self.view = (self.view + 1) % self.views.len();
                let (name, camera) = &self.views[self.view];
                self.camera = *camera;
                eprintln!("octaplay: {name}");
            }
            KeyCode::KeyH => self.style.half_splats = !self.style.half_splats,
            KeyCode::KeyP => self.screenshot_requested = true,
            _ => {}
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        match self.init(event_loop) {
            Ok(s) => {
                s.window.request_redraw();
                self.state = Some(s);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        // Draw continuously: frames stream the file in and show the frame rate.
        if let Some(st) = &self.state {
            st.window.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(st) = self.state.as_mut() else {
            return;
        };
        let result: Result<(), PlayerError> = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::Resized(s) => {
                st.resize(s.width, s.height);
                Ok(())
            }
            WindowEvent::ModifiersChanged(m) => {
                st.shift = m.state().shift_key();
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. } => match (event.state, event.physical_key) {
                (ElementState::Pressed, PhysicalKey::Code(KeyCode::Escape | KeyCode::KeyQ)) => {
                    event_loop.exit();
                    Ok(())
                }
                (ElementState::Pressed, PhysicalKey::Code(c)) if !event.repeat => st.key(c),
                _ => Ok(()),
            },
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => st.left = down,
                    MouseButton::Right | MouseButton::Middle => st.right = down,
                    _ => {}
                }
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x0, y0)) = st.cursor {
                    let (dx, dy) = ((position.x - x0) as f32, (position.y - y0) as f32);
                    let h = st.config.height.max(1) as f32;
                    if st.right || (st.left && st.shift) {
                        st.camera.pan(dx / h, dy / h);
                    } else if st.left {
                        st.camera.orbit(dx * 0.01, dy * 0.01);
                    }
                }
                st.cursor = Some((position.x, position.y));
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                st.camera.zoom(0.9f32.powf(lines));
                Ok(())
            }
            WindowEvent::RedrawRequested => {
                let r = st.upload().and_then(|()| st.draw());
                for w in st.lod.take_warnings() {
                    match self.opts.on_warning {
                        Some(f) => f(&w),
                        None => self.warnings.push(w),
                    }
                }
                r.and_then(|()| {
                    if st.screenshot_requested {
                        st.screenshot_requested = false;
                        let secs = std::time::SystemTime::now()
                            .duration_since(std::time::UNIX_EPOCH)
                            .map(|d| d.as_secs())
                            .unwrap_or(0);
                        st.screenshot(Path::new(&format!("octaplay-{secs}.png")))?;
                    }
                    if let Some((n, out)) = &self.opts.screenshot_after_frames
                        && st.frames >= *n
                        && st.complete()
                    {
                        st.screenshot(out)?;
                        event_loop.exit();
                    }
                    Ok(())
                })
            }
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }
}
