//! Offscreen rendering: one reusable renderer for many frames, files and
//! meshes, a thin front end over the streaming viewer ([`Lod`]): the same
//! selection, uploads and draw as the window, into an offscreen target read
//! back as an [`Image`].

use crate::camera::CameraSpec;
use crate::lod::{FileIndex, Lod, LodOptions};
use crate::render::{
    Globals, HEADLESS_FORMAT, MeshBuffers, Renderer, Shared, Targets, readback_texture,
};
use crate::{Camera, Gpu, GpuError, GpuOptions, Image, OptionError, PlayerError, Style, Warning};
use std::path::Path;
use std::sync::Arc;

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
    /// [`Camera::fit_box`] default view); used when `camera` is `None`.
    pub world_camera: CameraSpec,
    /// Background, half splats, MSAA, shading.
    pub style: Style,
    /// The selection rule (budgets or `--level`), the budgets and the colour mode.
    pub lod: LodOptions,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 768,
            camera: None,
            world_camera: CameraSpec::default(),
            style: Style::default(),
            lod: LodOptions::default(),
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
    lod: Option<Lod>,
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
            return Err(OptionError::ImageSize { width, height, max }.into());
        }
        let shared = Arc::new(Shared::new(&gpu.device));
        let offscreen = Offscreen::new(&gpu, width, height);
        let mut s = Self {
            gpu,
            shared,
            offscreen,
            width,
            height,
            lod: None,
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

    /// Stream the file at `path` (replacing any previous file) by the rule
    /// of `opts`: the level of detail within budgets, or one level's cut
    /// whole ([`LodOptions::level`]). The file is mapped and parsed once;
    /// nothing is uploaded until [`Headless::render`] or
    /// [`Headless::render_frame`].
    pub fn load(&mut self, path: &Path, opts: LodOptions) -> Result<(), PlayerError> {
        self.lod = None;
        let index = FileIndex::open(path)?;
        self.load_index(index, opts)
    }

    /// [`Headless::load`] for a file already opened.
    pub fn load_index(&mut self, index: FileIndex, opts: LodOptions) -> Result<(), PlayerError> {
        self.lod = None;
        self.lod = Some(Lod::with_index(
            &self.gpu,
            self.shared.clone(),
            index,
            opts,
        )?);
        Ok(())
    }

    /// The viewer of the file of [`Headless::load`], if any.
    pub fn viewer(&self) -> Option<&Lod> {
        self.lod.as_ref()
    }

    /// The viewer, to change its colour mode or threshold, or take its warnings.
    pub fn viewer_mut(&mut self) -> Option<&mut Lod> {
        self.lod.as_mut()
    }

    /// Render the loaded file after streaming converges (every node the view
    /// wants is resident): deterministic for a camera and budgets.
    pub fn render(&mut self, camera: &Camera, style: &Style) -> Result<Image, PlayerError> {
        let mut lod = self.lod.take().ok_or(PlayerError::NothingLoaded)?;
        let result = lod
            .converge(&self.gpu, camera, self.aspect(), self.height)
            .and_then(|()| self.draw_lod(&lod, camera, style));
        self.lod = Some(lod);
        result
    }

    /// Load until streaming converges for `camera`, without drawing.
    pub fn converge(&mut self, camera: &Camera) -> Result<(), PlayerError> {
        let aspect = self.aspect();
        let lod = self.lod.as_mut().ok_or(PlayerError::NothingLoaded)?;
        lod.converge(&self.gpu, camera, aspect, self.height)?;
        self.gpu.queue.submit([]);
        self.wait()
    }

    /// Select for `camera` and upload at most about `upload_bytes` of what the
    /// loader has read, without drawing; returns the statistics.
    pub fn step(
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
    pub fn render_frame(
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
        let globals = lod.globals(camera, self.aspect(), style);
        let device = self.gpu.device.clone();
        self.frame(style, &globals, |r, pass| {
            lod.draw(r, &device, pass);
        })
    }

    fn wait(&self) -> Result<(), PlayerError> {
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| PlayerError::Gpu(GpuError::Poll(e)))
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
        .map_err(|e| PlayerError::Gpu(GpuError::Poll(e)))?;
    rx.recv()
        .map_err(|_| PlayerError::Gpu(GpuError::MapDropped))?
        .map_err(|e| PlayerError::Gpu(GpuError::Map(e)))?;
    let mut rgba = Vec::with_capacity((width * height * 4) as usize);
    {
        let data = readback
            .slice(..)
            .get_mapped_range()
            .map_err(|e| PlayerError::Gpu(GpuError::MapRange(e)))?;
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

/// Render one frame of `file` into `out_png` (written atomically) through
/// the streaming viewer, after it converges; returns the warnings (damaged
/// nodes drawn as an ancestor) for the caller to show. `opts.lod` chooses the
/// rule: a `--level` cut that does not fit in `--vram` is an error naming
/// the figures ([`crate::CutTooLarge`]), never drawn in part.
pub fn render_file_to_png(
    file: &Path,
    out_png: &Path,
    opts: &RenderOptions,
) -> Result<Vec<Warning>, PlayerError> {
    let (image, warnings) = render_file(file, opts)?;
    image.save_png(out_png)?;
    Ok(warnings)
}

/// Render one frame of `file` through the streaming viewer, after it converges, into
/// an [`Image`] (what [`render_file_to_png`] writes; the Python bindings' `render`),
/// with the warnings (damaged nodes drawn as an ancestor).
pub fn render_file(
    file: &Path,
    opts: &RenderOptions,
) -> Result<(Image, Vec<Warning>), PlayerError> {
    let aspect = opts.width as f32 / opts.height as f32;
    // Map, parse and validate once, and resolve the camera, before touching the GPU.
    let index = FileIndex::open(file)?;
    let camera = match opts.camera {
        Some(c) => c,
        None => opts.world_camera.resolve(&index, aspect)?,
    };
    let mut h = Headless::new(opts.width, opts.height)?;
    h.load_index(index, opts.lod)?;
    let image = h.render(&camera, &opts.style)?;
    let lod = h.lod.as_mut().ok_or(PlayerError::NothingLoaded)?;
    // Everything drawn came from the mapped file: is it still the file?
    lod.intact()?;
    let warnings = lod.take_warnings();
    Ok((image, warnings))
}
