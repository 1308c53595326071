//! Side-by-side figures: crop panels to the object, tile them, write small PNGs.

use super::QualityError;
use octasplat_player::Image;
use std::path::Path;

/// The box `(x0, y0, x1, y1)` (exclusive ends) holding every non-`background`
/// pixel of all `images` (same size), grown by `margin` and clamped; the whole
/// image when nothing is drawn.
pub fn content_box(images: &[&Image], background: [u8; 3], margin: u32) -> (u32, u32, u32, u32) {
    let (w, h) = (images[0].width, images[0].height);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for img in images {
        for (x, y, p) in img.pixels() {
            if p[..3] != background {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x + 1);
                y1 = y1.max(y + 1);
            }
        }
    }
    if x0 >= x1 {
        return (0, 0, w, h);
    }
    (
        x0.saturating_sub(margin),
        y0.saturating_sub(margin),
        (x1 + margin).min(w),
        (y1 + margin).min(h),
    )
}

/// The part `(x0, y0, x1, y1)` of `img`.
pub fn crop(img: &Image, b: (u32, u32, u32, u32)) -> Image {
    let (x0, y0, x1, y1) = b;
    let mut rgba = Vec::with_capacity(((x1 - x0) * (y1 - y0) * 4) as usize);
    for y in y0..y1 {
        let s = ((y * img.width + x0) * 4) as usize;
        rgba.extend_from_slice(&img.rgba[s..s + ((x1 - x0) * 4) as usize]);
    }
    Image {
        width: x1 - x0,
        height: y1 - y0,
        rgba,
    }
}

/// Tile `rows` of panels (every panel of a row the same height) with `gap`
/// pixels of `background` between them.
pub fn tile(rows: &[Vec<Image>], gap: u32, background: [u8; 3]) -> Image {
    let row_w = |r: &Vec<Image>| {
        r.iter().map(|i| i.width).sum::<u32>() + gap * (r.len() as u32).saturating_sub(1)
    };
    let width = rows.iter().map(row_w).max().unwrap_or(0);
    let height = rows
        .iter()
        .map(|r| r.iter().map(|i| i.height).max().unwrap_or(0))
        .sum::<u32>()
        + gap * (rows.len() as u32).saturating_sub(1);
    let mut out = Image::filled(
        width,
        height,
        [background[0], background[1], background[2], 255],
    );
    let mut y = 0;
    for r in rows {
        let mut x = 0;
        for p in r {
            for py in 0..p.height {
                let d = (((y + py) * width + x) * 4) as usize;
                let s = (py * p.width * 4) as usize;
                out.rgba[d..d + (p.width * 4) as usize]
                    .copy_from_slice(&p.rgba[s..s + (p.width * 4) as usize]);
            }
            x += p.width + gap;
        }
        y += r.iter().map(|i| i.height).max().unwrap_or(0) + gap;
    }
    out
}

/// Write `img` as an 8-bit greyscale PNG (Rec. 601 luma, alpha dropped,
/// best compression), atomically: the renders use one neutral material, so
/// grey loses nothing the figures show and keeps them a third of the size.
pub fn save_grey_png(img: &Image, path: &Path) -> Result<(), QualityError> {
    let err = |what: String| QualityError::Figure {
        path: path.to_path_buf(),
        what,
    };
    let grey: Vec<u8> = img
        .rgba
        .chunks_exact(4)
        .map(|p| {
            (0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])).round()
                as u8
        })
        .collect();
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, img.width, img.height);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
        w.write_image_data(&grey).map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))?;
    }
    // The project's one atomic output (registered for removal on a signal, 0644).
    let mut f =
        octasplat_format::atomic::AtomicFile::create(path).map_err(|e| err(e.to_string()))?;
    std::io::Write::write_all(&mut f, &bytes).map_err(|e| err(e.to_string()))?;
    f.commit().map_err(|e| err(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_box_crop_and_tile() {
        let mut a = Image::filled(10, 8, [255, 255, 255, 255]);
        let i = ((3 * 10 + 4) * 4) as usize;
        a.rgba[i..i + 4].copy_from_slice(&[1, 2, 3, 255]);
        let b = content_box(&[&a], [255; 3], 1);
        assert_eq!(b, (3, 2, 6, 5));
        let c = crop(&a, b);
        assert_eq!((c.width, c.height), (3, 3));
        assert_eq!(c.pixel(1, 1), [1, 2, 3, 255]);
        let t = tile(&[vec![c.clone(), c.clone()], vec![c.clone()]], 2, [0, 0, 0]);
        assert_eq!((t.width, t.height), (8, 8));
        assert_eq!(t.pixel(1 + 5, 1), [1, 2, 3, 255]);
        assert_eq!(t.pixel(3, 0), [0, 0, 0, 255]);
        let empty = Image::filled(4, 4, [255, 255, 255, 255]);
        assert_eq!(content_box(&[&empty], [255; 3], 1), (0, 0, 4, 4));
    }
}
