//! The quality harness (`QUALITY.md`): curved octagons against flat splats,
//! halved splats and the reference mesh, measured on real scans.
//!
//! For a scan with a reference mesh, [`harness::measure`] bakes the points
//! twice (curved: the default bake; flat: [`octasplat_bake::BakeOptions::flat`],
//! `octabake bake --flat`), renders the mesh (per-vertex normals averaged from
//! its faces, [`mesh::Mesh::vertex_normals`]), the curved splats, the flat
//! splats and the curved splats halved about their centres from the same
//! cameras with the player's one shader, and scores each view against the
//! mesh ([`metrics::score`]): hole and blob fractions of the silhouette, PSNR
//! and SSIM over the mesh's object pixels, and the angle between the normal
//! passes. [`figure_of`] renders the side-by-side figures.

pub mod figure;
pub mod harness;
pub mod mesh;
pub mod metrics;

pub use harness::{
    Case, CaseScores, HarnessOptions, Prepared, Variant, ViewScores, ViewSet, measure,
};
pub use mesh::Mesh;
pub use metrics::{Renders, Scores};

use octasplat_player::{Camera, Headless};
use std::path::PathBuf;

/// Everything that can make a quality run fail; each variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum QualityError {
    /// A data file the harness needs is not there.
    #[error(
        "{}: missing; the quality harness needs the real scans of ../shared/data (see its PROVENANCE.md)",
        path.display()
    )]
    MissingData {
        /// The missing file.
        path: PathBuf,
    },
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A reference mesh is malformed.
    #[error("{}: {what}", path.display())]
    Mesh {
        /// The mesh file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A bake failed.
    #[error(transparent)]
    Bake(#[from] octasplat_bake::BakeError),
    /// Rendering failed.
    #[error(transparent)]
    Player(#[from] octasplat_player::PlayerError),
    /// A baked file could not be read back.
    #[error("{}: {source}", path.display())]
    Format {
        /// The splat file.
        path: PathBuf,
        /// What the format crate found.
        source: octasplat_format::FormatError,
    },
    /// A figure could not be written.
    #[error("{}: cannot write the figure: {what}", path.display())]
    Figure {
        /// The PNG.
        path: PathBuf,
        /// Why.
        what: String,
    },
    /// Two things that must agree do not.
    #[error("{0}")]
    Inconsistent(String),
}

/// Zoom factor of the close-up row of [`figure_of`] (the field of view is divided by it).
pub const CLOSE_UP_ZOOM: f32 = 3.5;

/// A figure of `prepared`: one row per camera of `cameras` plus a close-up of
/// the first (same eye, [`CLOSE_UP_ZOOM`] × narrower field of view), one
/// column per variant of `variants` (in [`Variant::ALL`] order), each panel
/// `size` pixels square before cropping to the row's content, antialiased.
pub fn figure_of(
    prepared: &Prepared,
    headless: &mut Headless,
    cameras: &[Camera],
    variants: &[Variant],
) -> Result<octasplat_player::Image, QualityError> {
    let mut cams = cameras.to_vec();
    if let Some(first) = cameras.first() {
        cams.push(Camera {
            fov_y_deg: first.fov_y_deg / CLOSE_UP_ZOOM,
            ..*first
        });
    }
    let renders = prepared.render_all(headless, &cams, true, false)?;
    let columns: Vec<usize> = Variant::ALL
        .iter()
        .enumerate()
        .filter(|(_, v)| variants.contains(v))
        .map(|(i, _)| i)
        .collect();
    let rows: Vec<Vec<octasplat_player::Image>> = (0..cams.len())
        .map(|r| {
            let imgs: Vec<&octasplat_player::Image> =
                columns.iter().map(|&c| &renders[c][r].lit).collect();
            let b = figure::content_box(&imgs, harness::BACKGROUND, 4);
            imgs.iter().map(|i| figure::crop(i, b)).collect()
        })
        .collect();
    Ok(figure::tile(&rows, 6, harness::BACKGROUND))
}
