//! The silhouette mask: a boolean per pixel, from the analytic silhouette of a
//! sphere or from an image's non-background pixels, with disk erosion and dilation.
//!
//! Kept in the library (not the test kit) because the quality harness
//! (`src/quality/metrics.rs`) measures coverage and holes with it at run time;
//! the tests reach it through `octasplat_testkit` as well.

use crate::{Camera, Image};
use glam::Vec3;

/// A boolean per pixel, row-major from the top left.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` flags.
    pub bits: Vec<bool>,
}

impl Mask {
    /// Flag of pixel (`x`, `y`).
    pub fn get(&self, x: u32, y: u32) -> bool {
        self.bits[(y * self.width + x) as usize]
    }

    /// Pixels whose centre ray hits the sphere (the analytic silhouette).
    pub fn sphere(camera: &Camera, width: u32, height: u32, centre: Vec3, radius: f32) -> Self {
        let mut bits = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let (o, d) = camera.pixel_ray(x as f32, y as f32, width, height);
                let oc = o - centre;
                let b = oc.dot(d);
                let c = oc.length_squared() - radius * radius;
                bits.push(b * b - c >= 0.0 && (-b + (b * b - c).max(0.0).sqrt()) > 0.0);
            }
        }
        Self {
            width,
            height,
            bits,
        }
    }

    /// Pixels of `image` that are not exactly `background`.
    pub fn not_background(image: &Image, background: [u8; 3]) -> Self {
        Self {
            width: image.width,
            height: image.height,
            bits: image
                .rgba
                .chunks_exact(4)
                .map(|p| p[..3] != background)
                .collect(),
        }
    }

    fn morph(&self, r: i32, all: bool) -> Self {
        let (w, h) = (self.width as i32, self.height as i32);
        let mut bits = vec![false; self.bits.len()];
        for y in 0..h {
            for x in 0..w {
                let mut acc = all;
                'n: for dy in -r..=r {
                    for dx in -r..=r {
                        if dx * dx + dy * dy > r * r {
                            continue;
                        }
                        let (nx, ny) = (x + dx, y + dy);
                        let v = nx >= 0
                            && ny >= 0
                            && nx < w
                            && ny < h
                            && self.get(nx as u32, ny as u32);
                        if all && !v {
                            acc = false;
                            break 'n;
                        }
                        if !all && v {
                            acc = true;
                            break 'n;
                        }
                    }
                }
                bits[(y * w + x) as usize] = acc;
            }
        }
        Self {
            width: self.width,
            height: self.height,
            bits,
        }
    }

    /// Erosion by a disk of radius `r` pixels (outside the image counts as unset).
    pub fn eroded(&self, r: u32) -> Self {
        self.morph(r as i32, true)
    }

    /// Dilation by a disk of radius `r` pixels.
    pub fn dilated(&self, r: u32) -> Self {
        self.morph(r as i32, false)
    }

    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.bits.iter().filter(|&&b| b).count()
    }

    /// Number of pixels set here and unset in `other` (of the same size): the
    /// holes `other` leaves in this mask.
    pub fn count_outside(&self, other: &Mask) -> usize {
        self.bits
            .iter()
            .zip(&other.bits)
            .filter(|&(&a, &b)| a && !b)
            .count()
    }
}
