//! RGBA8 images: PNG reading and atomic writing.

use crate::{ImageError, PlayerError};
use std::path::Path;

/// An RGBA8 image, rows top to bottom (pixel (0,0) is the top left).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, row-major from the top-left pixel.
    pub rgba: Vec<u8>,
}

impl Image {
    /// An image filled with one colour.
    pub fn filled(width: u32, height: u32, rgba: [u8; 4]) -> Self {
        Self {
            width,
            height,
            rgba: rgba.repeat((width * height) as usize),
        }
    }

    /// The pixel at column `x`, row `y`.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }

    /// Iterate over `(x, y, rgba)`.
    pub fn pixels(&self) -> impl Iterator<Item = (u32, u32, [u8; 4])> + '_ {
        self.rgba.chunks_exact(4).enumerate().map(|(i, p)| {
            let i = i as u32;
            (i % self.width, i / self.width, [p[0], p[1], p[2], p[3]])
        })
    }

    /// Encode as PNG bytes (RGBA8).
    pub fn encode_png(&self) -> Result<Vec<u8>, ImageError> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header()?;
            w.write_image_data(&self.rgba)?;
            w.finish()?;
        }
        Ok(out)
    }

    /// Write a PNG atomically: a temporary file beside `path`, then a rename,
    /// so `path` is never left half-written.
    pub fn save_png(&self, path: &Path) -> Result<(), PlayerError> {
        let err = |source: ImageError| PlayerError::Image {
            path: path.to_path_buf(),
            source,
        };
        let bytes = self.encode_png().map_err(err)?;
        // The project's one atomic output (registered for removal on a signal,
        // locked by this writer, 0644 like any output).
        let mut f = octasplat_format::atomic::AtomicFile::create(path)
            .map_err(|e| err(ImageError::Output(e)))?;
        std::io::Write::write_all(&mut f, &bytes).map_err(|e| err(ImageError::Io(e)))?;
        f.commit().map_err(|e| err(ImageError::Output(e)))?;
        Ok(())
    }

    /// Read a PNG (any 8-bit colour type is converted to RGBA8).
    pub fn load_png(path: &Path) -> Result<Self, PlayerError> {
        let err = |source: ImageError| PlayerError::Image {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(|e| err(ImageError::Io(e)))?;
        let mut dec = png::Decoder::new(std::io::BufReader::new(file));
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = dec.read_info().map_err(|e| err(e.into()))?;
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| err(ImageError::TooLarge))?;
        let mut buf = vec![0; size];
        let info = reader.next_frame(&mut buf).map_err(|e| err(e.into()))?;
        buf.truncate(info.buffer_size());
        let rgba = match info.color_type {
            png::ColorType::Rgba => buf,
            png::ColorType::Rgb => buf
                .chunks_exact(3)
                .flat_map(|p| [p[0], p[1], p[2], 255])
                .collect(),
            png::ColorType::GrayscaleAlpha => buf
                .chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0], p[1]])
                .collect(),
            png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g, 255]).collect(),
            png::ColorType::Indexed => return Err(err(ImageError::Palette)),
        };
        Ok(Self {
            width: info.width,
            height: info.height,
            rgba,
        })
    }
}
