//! Offscreen rendering: one reusable renderer for many frames, files and meshes.

use crate::camera::CameraSpec;
use crate::lod::{FileIndex, Lod, LodOptions};
use crate::render::ColorMode;
use crate::render::{
    Globals, HEADLESS_FORMAT, MeshBuffers, Renderer, Shared, Targets, readback_texture,
};
use crate::scene::{LoadLimits, Scene};
use crate::{Camera, Gpu, GpuOptions, Image, PlayerError, Style};
use octasplat_format::{SplatFile, mmap::MappedFile};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Bytes queued per upload step before a submit (bounds staging memory).
pub const UPLOAD_STEP_BYTES: u64 = 64 << 20;

/// What [`Headless::load`] did.
#[derive(Clone, Debug)]
pub struct LoadReport {
    /// Splats in the drawn level cut.
    pub total_splats: u64,
    /// Splats on the GPU (fewer when the file does not fit).
    pub loaded_splats: u64,
    /// Bytes uploaded (splat records and colours).
    pub bytes: u64,
    /// Seconds from the start of buffer creation to the upload being complete on the GPU.
    pub seconds: f64,
    /// Set when the file does not fit in GPU memory.
    pub warning: Option<String>,
}

/// Options of [`render_file_to_png`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Camera in the local frame; `None`: [`RenderOptions::world_camera`].
    pub camera: Option<Camera>,
    /// Camera in world coordinates, resolved against the file (empty: the
    /// [`Camera::home`] view); used when `camera` is `None`.
    pub world_camera: CameraSpec,
    /// Background, half splats, MSAA, shading.
    pub style: Style,
    /// Draw this level's cut (`level_cut(L)`, 0 is the finest) instead of
    /// choosing the level of detail per node (`None`, the default).
    pub level: Option<u8>,
    /// Budgets and threshold of the level of detail (when `level` is `None`).
    pub lod: LodOptions,
    /// Colour mode (`None`: the file's default, see
    /// [`crate::lod::default_color_mode`]); level-of-detail mode only.
    pub color: Option<ColorMode>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 768,
            camera: None,
            world_camera: CameraSpec::default(),
            style: Style::default(),
            level: None,
            lod: LodOptions::default(),
            color: None,
        }
    }
}

/// The offscreen path shared by headless rendering and window screenshots:
/// pipelines and attachments per sample count, and a readback texture, of
/// one size.
pub(crate) struct Offscreen {
    renderers: Vec<(Renderer, Targets)>,
    output: wgpu::Texture,
    width: u32,
    height: u32,
}

impl Offscreen {
    /// Offscreen targets of `width` × `height` on `gpu`.
    pub(crate) fn new(gpu: &Gpu, width: u32, height: u32) -> Self {
        Self {
            renderers: Vec::new(),
            output: readback_texture(&gpu.device, width, height, "offscreen output"),
            width,
            height,
        }
    }

    fn renderer_index(&mut self, gpu: &Gpu, shared: &Arc<Shared>, samples: u32) -> usize {
        if let Some(i) = self
            .renderers
            .iter()
            .position(|(r, _)| r.samples == samples)
        {
            return i;
        }
        let d = &gpu.device;
        let r = Renderer::new(d, shared.clone(), HEADLESS_FORMAT, samples);
        let t = Targets::new(d, self.width, self.height, HEADLESS_FORMAT, samples);
        self.renderers.push((r, t));
        self.renderers.len() - 1
    }

    /// Write `globals`, run `draw` in a pass that clears to the style's
    /// background (multisampled per `style.msaa`), and read the image back.
    pub(crate) fn frame(
        &mut self,
        gpu: &Gpu,
        shared: &Arc<Shared>,
        style: &Style,
        globals: &Globals,
        draw: impl FnOnce(&Renderer, &mut wgpu::RenderPass<'_>),
    ) -> Result<Image, PlayerError> {
        let samples = if style.msaa {
            gpu.msaa_samples(HEADLESS_FORMAT)
        } else {
            1
        };
        let ri = self.renderer_index(gpu, shared, samples);
        let (renderer, targets) = &self.renderers[ri];
        gpu.queue
            .write_buffer(&shared.uniforms, 0, bytemuck::bytes_of(globals));
        let view = self.output.create_view(&Default::default());
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = targets.begin_pass(&mut encoder, &view, style.background);
            draw(renderer, &mut pass);
        }
        read_back(gpu, encoder, &self.output, self.width, self.height)
    }
}

/// A headless renderer of one image size, reusable for many frames.
pub struct Headless {
    gpu: Gpu,
    shared: Arc<Shared>,
    offscreen: Offscreen,
    width: u32,
    height: u32,
    scene: Option<Scene>,
    lod: Option<Lod>,
    level: u8,
}

impl Headless {
    /// A renderer of `width` × `height` images on the default adapter ([`GpuOptions::default`]).
    pub fn new(width: u32, height: u32) -> Result<Self, PlayerError> {
        Self::with_options(width, height, GpuOptions::default())
    }

    /// A renderer on the adapter `opts` picks.
    pub fn with_options(width: u32, height: u32, opts: GpuOptions) -> Result<Self, PlayerError> {
        let gpu = Gpu::new(opts)?;
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(PlayerError::BadOption(format!(
                "image size {width}x{height} must be between 1x1 and {max}x{max}"
            )));
        }
        let shared = Arc::new(Shared::new(&gpu.device));
        let offscreen = Offscreen::new(&gpu, width, height);
        let mut s = Self {
            gpu,
            shared,
            offscreen,
            width,
            height,
            scene: None,
            lod: None,
            level: 0,
        };
        s.gpu.take_error()?;
        s.offscreen.renderer_index(&s.gpu, &s.shared, 1);
        Ok(s)
    }

    /// The adapter, device and queue.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Image size.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Draw `level_cut(level)` in the files loaded from now on (0, the
    /// default, is the finest level).
    pub fn set_level(&mut self, level: u8) {
        self.level = level;
    }

    /// The loaded scene, if any.
    pub fn scene(&self) -> Option<&Scene> {
        self.scene.as_ref()
    }

    /// Upload a whole file (replacing any previous one) and wait for it to be on the GPU.
    pub fn load(&mut self, file: &SplatFile<'_>) -> Result<LoadReport, PlayerError> {
        self.load_with(file, "splat file", LoadLimits::of(&self.gpu.device))
    }

    /// [`Headless::load`] with a name for messages and explicit limits.
    pub fn load_with(
        &mut self,
        file: &SplatFile<'_>,
        name: &str,
        limits: LoadLimits,
    ) -> Result<LoadReport, PlayerError> {
        self.scene = None;
        self.lod = None;
        let start = Instant::now();
        let mut scene = Scene::new(
            &self.gpu.device,
            &self.shared,
            file,
            name,
            limits,
            self.level,
        )?;
        let mut bytes = 0;
        while !scene.is_complete() {
            bytes += scene.upload(&self.gpu.queue, file, UPLOAD_STEP_BYTES);
            self.gpu.queue.submit([]);
            self.wait()?;
        }
        self.gpu.take_error()?;
        let report = LoadReport {
            total_splats: scene.total_splats,
            loaded_splats: scene.loaded_splats,
            bytes,
            seconds: start.elapsed().as_secs_f64(),
            warning: scene.warning.clone(),
        };
        self.scene = Some(scene);
        Ok(report)
    }

    /// Start loading `file` without uploading anything: then call
    /// [`Headless::upload_step`] and render whenever you like (the loaded
    /// nodes are drawn).
    pub fn begin_load(&mut self, file: &SplatFile<'_>, name: &str) -> Result<(), PlayerError> {
        self.lod = None;
        self.scene = Some(Scene::new(
            &self.gpu.device,
            &self.shared,
            file,
            name,
            LoadLimits::of(&self.gpu.device),
            self.level,
        )?);
        Ok(())
    }

    /// Queue about `budget_bytes` more of the file begun with [`Headless::begin_load`];
    /// returns whether the upload is complete.
    pub fn upload_step(
        &mut self,
        file: &SplatFile<'_>,
        budget_bytes: u64,
    ) -> Result<bool, PlayerError> {
        let scene = self.scene.as_mut().ok_or(PlayerError::NothingLoaded)?;
        scene.upload(&self.gpu.queue, file, budget_bytes);
        Ok(scene.is_complete())
    }

    /// Stream the file at `path` with level of detail within budgets
    /// (replacing any previous file): the file is mapped and parsed once;
    /// nothing is uploaded until [`Headless::render_lod`] or
    /// [`Headless::render_lod_frame`].
    pub fn load_lod(&mut self, path: &Path, opts: LodOptions) -> Result<(), PlayerError> {
        self.scene = None;
        self.lod = None;
        let index = FileIndex::open(path)?;
        self.lod = Some(Lod::with_index(
            &self.gpu,
            self.shared.clone(),
            index,
            opts,
        )?);
        Ok(())
    }

    /// The streamed file of [`Headless::load_lod`], if any.
    pub fn lod(&self) -> Option<&Lod> {
        self.lod.as_ref()
    }

    /// The streamed file, to change its colour mode or threshold.
    pub fn lod_mut(&mut self) -> Option<&mut Lod> {
        self.lod.as_mut()
    }

    /// Render the streamed file after loading converges (every node the view
    /// wants is resident): deterministic for a camera and budgets.
    pub fn render_lod(&mut self, camera: &Camera, style: &Style) -> Result<Image, PlayerError> {
        let mut lod = self.lod.take().ok_or(PlayerError::NothingLoaded)?;
        let result = lod
            .converge(&self.gpu, camera, self.aspect(), self.height)
            .and_then(|()| self.draw_lod(&lod, camera, style));
        self.lod = Some(lod);
        result
    }

    /// Load until streaming converges for `camera`, without drawing.
    pub fn lod_converge(&mut self, camera: &Camera) -> Result<(), PlayerError> {
        let aspect = self.aspect();
        let lod = self.lod.as_mut().ok_or(PlayerError::NothingLoaded)?;
        lod.converge(&self.gpu, camera, aspect, self.height)?;
        self.gpu.queue.submit([]);
        self.wait()
    }

    /// Select for `camera` and upload at most about `upload_bytes` of what the
    /// loader has read, without drawing; returns the statistics.
    pub fn lod_step(
        &mut self,
        camera: &Camera,
        upload_bytes: u64,
    ) -> Result<crate::LodStats, PlayerError> {
        let aspect = self.aspect();
        let lod = self.lod.as_mut().ok_or(PlayerError::NothingLoaded)?;
        lod.select(camera, aspect, self.height);
        lod.pump(&self.gpu, upload_bytes, false)?;
        Ok(lod.stats())
    }

    /// One streaming frame: select, upload at most about `upload_bytes` of
    /// what the loader has read (without waiting for it), then draw what is
    /// resident, as the window does each frame.
    pub fn render_lod_frame(
        &mut self,
        camera: &Camera,
        style: &Style,
        upload_bytes: u64,
    ) -> Result<Image, PlayerError> {
        let mut lod = self.lod.take().ok_or(PlayerError::NothingLoaded)?;
        lod.select(camera, self.aspect(), self.height);
        let result = lod
            .pump(&self.gpu, upload_bytes, false)
            .and_then(|_| self.draw_lod(&lod, camera, style));
        self.lod = Some(lod);
        result
    }

    fn draw_lod(
        &mut self,
        lod: &Lod,
        camera: &Camera,
        style: &Style,
    ) -> Result<Image, PlayerError> {
        let mask = lod.attr_layout().map_or(0, |a| a.mask);
        let globals = Globals::new(camera, self.aspect(), lod.bounds, style)
            .with_color(lod.color_mode, mask, lod.up_vector(), lod.bounds)
            .with_intensity_max(lod.intensity_max);
        let device = self.gpu.device.clone();
        self.frame(style, &globals, |r, pass| {
            lod.draw(r, &device, pass);
        })
    }

    /// A camera fitting the loaded scene ([`Camera::fit_up`] with the file's up axis).
    pub fn fit_camera(&self) -> Result<Camera, PlayerError> {
        let s = self.scene.as_ref().ok_or(PlayerError::NothingLoaded)?;
        Ok(Camera::fit_up(
            s.bounds.0,
            s.bounds.1,
            self.width as f32 / self.height as f32,
            s.up_axis,
        ))
    }

    fn wait(&self) -> Result<(), PlayerError> {
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| PlayerError::Gpu(e.to_string()))
    }

    /// Render the loaded file.
    pub fn render(&mut self, camera: &Camera, style: &Style) -> Result<Image, PlayerError> {
        let scene = self.scene.take().ok_or(PlayerError::NothingLoaded)?;
        let globals = Globals::new(camera, self.aspect(), scene.bounds, style);
        let vp = glam::Mat4::from_cols_array_2d(&globals.view_proj);
        let device = self.gpu.device.clone();
        let result = self.frame(style, &globals, |r, pass| {
            scene.draw(r, &device, pass, &vp);
        });
        self.scene = Some(scene);
        result
    }

    /// Render a triangle mesh (local-frame f32 positions, per-vertex normals,
    /// u32 indices) with the same pipeline state and fragment shader as splats.
    pub fn render_mesh(
        &mut self,
        positions: &[[f32; 3]],
        normals: &[[f32; 3]],
        indices: &[u32],
        camera: &Camera,
        style: &Style,
    ) -> Result<Image, PlayerError> {
        let mesh = MeshBuffers::new(&self.gpu.device, positions, normals, indices)?;
        let globals = Globals::new(camera, self.aspect(), mesh.bounds, style);
        self.frame(style, &globals, |r, pass| r.draw_mesh(pass, &mesh))
    }

    fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    fn frame(
        &mut self,
        style: &Style,
        globals: &Globals,
        draw: impl FnOnce(&Renderer, &mut wgpu::RenderPass<'_>),
    ) -> Result<Image, PlayerError> {
        self.offscreen
            .frame(&self.gpu, &self.shared, style, globals, draw)
    }
}

/// Finish `encoder` with a copy of `texture` (RGBA8 or BGRA8, `width` ×
/// `height`), submit, wait and return the pixels as RGBA8.
pub(crate) fn read_back(
    gpu: &Gpu,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    width: u32,
    height: u32,
) -> Result<Image, PlayerError> {
    let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(padded_row) * u64::from(height),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    gpu.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    readback
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| drop(tx.send(r)));
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| PlayerError::Gpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| PlayerError::Gpu(e.to_string()))?
        .map_err(|e| PlayerError::Gpu(e.to_string()))?;
    let mut rgba = Vec::with_capacity((width * height * 4) as usize);
    {
        let data = readback
            .slice(..)
            .get_mapped_range()
            .map_err(|e| PlayerError::Gpu(e.to_string()))?;
        for row in data.chunks_exact(padded_row as usize) {
            rgba.extend_from_slice(&row[..(width * 4) as usize]);
        }
    }
    readback.unmap();
    if texture.format().remove_srgb_suffix() == wgpu::TextureFormat::Bgra8Unorm {
        for p in rgba.chunks_exact_mut(4) {
            p.swap(0, 2);
        }
    }
    gpu.take_error()?;
    Ok(Image {
        width,
        height,
        rgba,
    })
}

/// Open, validate and map `path`.
pub fn open_file(path: &Path) -> Result<MappedFile, PlayerError> {
    MappedFile::open(path).map_err(|source| PlayerError::File {
        path: path.to_path_buf(),
        source,
    })
}

/// Parse mapped bytes, naming `path` in errors.
pub fn parse_file<'a>(path: &Path, bytes: &'a [u8]) -> Result<SplatFile<'a>, PlayerError> {
    SplatFile::parse(bytes).map_err(|source| PlayerError::File {
        path: path.to_path_buf(),
        source,
    })
}

/// Render one frame of `file` into `out_png` (written atomically). A file
/// that does not fit in GPU memory is drawn partially, with the reason on stderr.
pub fn render_file_to_png(
    file: &Path,
    out_png: &Path,
    opts: &RenderOptions,
) -> Result<(), PlayerError> {
    let aspect = opts.width as f32 / opts.height as f32;
    if opts.level.is_none() {
        // Map, parse and validate once, and resolve the camera, before touching the GPU.
        let index = FileIndex::open(file)?;
        let camera = match opts.camera {
            Some(c) => c,
            None => opts
                .world_camera
                .resolve(index.bounds, index.origin, index.up_axis, aspect)?,
        };
        let mut h = Headless::new(opts.width, opts.height)?;
        let mut lod = Lod::with_index(&h.gpu, h.shared.clone(), index, opts.lod)?;
        if let Some(c) = opts.color {
            lod.color_mode = c;
        }
        h.scene = None;
        h.lod = Some(lod);
        let image = h.render_lod(&camera, &opts.style)?;
        if let Some(lod) = &h.lod {
            lod.intact()?;
        }
        return image.save_png(out_png);
    }
    let mapped = open_file(file)?;
    let splats = parse_file(file, mapped.bytes())?;
    let (lo, hi) = splats.bounds();
    let camera = match opts.camera {
        Some(c) => c,
        None => opts.world_camera.resolve(
            (lo.into(), hi.into()),
            splats.origin(),
            splats.up_axis(),
            aspect,
        )?,
    };
    let mut h = Headless::new(opts.width, opts.height)?;
    let level = opts.level.unwrap_or(0);
    let class = crate::AdapterClass::of(&h.gpu.adapter.get_info());
    crate::scene::check_cut_overhead(
        &splats,
        &file.display().to_string(),
        level,
        class,
        opts.lod.vram,
    )?;
    h.set_level(level);
    let report = h.load_with(
        &splats,
        &file.display().to_string(),
        LoadLimits::of(&h.gpu.device),
    )?;
    if let Some(w) = &report.warning {
        eprintln!("warning: {w}");
    }
    let image = h.render(&camera, &opts.style)?;
    // Everything drawn came from the mapped file: is it still the file?
    mapped.check_intact().map_err(|source| PlayerError::File {
        path: file.to_path_buf(),
        source,
    })?;
    image.save_png(out_png)
}
