//! Bake a scan into curved and flat splats, render them and a reference mesh
//! from the same cameras with the same shader, and score every view.

use super::QualityError;
use super::mesh::{LocalMesh, Mesh};
use super::metrics::{Renders, Scores, score};
use glam::Vec3;
use octasplat_bake::BakeOptions;
use octasplat_player::{Camera, GpuOptions, Headless, Image, LodOptions, Shading, Style};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Background of every render (exact, so object masks are exact).
pub const BACKGROUND: [u8; 3] = [255, 255, 255];

/// What is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The reference triangle mesh, per-vertex normals averaged from its faces.
    Mesh,
    /// octasplat's curved octagons (the default bake).
    Curved,
    /// The same octagons with no polynomial lift and one normal per splat (`octabake bake --flat`).
    Flat,
    /// The curved octagons halved about their centres (paper Figure 5(d)).
    Halved,
}

impl Variant {
    /// The splat variants, in table order.
    pub const SPLATS: [Variant; 3] = [Variant::Curved, Variant::Flat, Variant::Halved];
    /// Every variant, in figure order.
    pub const ALL: [Variant; 4] = [
        Variant::Mesh,
        Variant::Curved,
        Variant::Flat,
        Variant::Halved,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Mesh => "mesh",
            Variant::Curved => "curved",
            Variant::Flat => "flat",
            Variant::Halved => "halved",
        }
    }
}

/// The cameras of a case: `count` views spread evenly over `azimuth_span_deg`
/// of azimuth (centred on the front), at `elevation_deg`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewSet {
    /// Number of views.
    pub count: usize,
    /// Azimuth range in degrees (360: a full orbit).
    pub azimuth_span_deg: f32,
    /// Elevation above the horizontal plane (degrees).
    pub elevation_deg: f32,
}

/// One scan with a reference surface.
#[derive(Clone, Debug)]
pub struct Case {
    /// Short name (`bunny`, `igea`, ...).
    pub name: String,
    /// The points to bake.
    pub points: PathBuf,
    /// The reference mesh (world coordinates, same frame as the points).
    pub mesh: Mesh,
    /// The model's up direction (world).
    pub up: Vec3,
    /// The model's front direction (world): azimuth 0 looks from there.
    pub front: Vec3,
    /// The views.
    pub views: ViewSet,
    /// Bake options of the curved variant (the flat one sets `flat`).
    pub bake: BakeOptions,
}

/// Image size and adapter of a harness run.
#[derive(Clone, Copy, Debug)]
pub struct HarnessOptions {
    /// Width and height of the square metric renders.
    pub size: u32,
    /// Adapter choice.
    pub gpu: GpuOptions,
}

impl Default for HarnessOptions {
    fn default() -> Self {
        Self {
            size: 256,
            gpu: GpuOptions::default(),
        }
    }
}

/// A case baked and ready to render: the two splat files and the mesh in their local frame.
pub struct Prepared {
    _dir: tempfile::TempDir,
    /// The curved splat file.
    pub curved: PathBuf,
    /// The flat splat file.
    pub flat: PathBuf,
    /// Splats in each file.
    pub splats: u64,
    /// Seconds of the curved bake.
    pub bake_seconds: f64,
    /// The mesh in the files' local frame.
    pub mesh: LocalMesh,
    /// Bounds of the mesh, local frame.
    pub bounds: (Vec3, Vec3),
    /// Up, unit.
    pub up: Vec3,
    /// Front, unit and orthogonal to up.
    pub front: Vec3,
}

/// The scores of one view: one entry per splat variant.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewScores {
    /// `az+060` style view label.
    pub view: String,
    /// Scores of each splat variant against the mesh.
    pub scores: Vec<(Variant, Scores)>,
}

impl ViewScores {
    /// The scores of `v`.
    pub fn of(&self, v: Variant) -> Option<&Scores> {
        self.scores.iter().find(|(x, _)| *x == v).map(|(_, s)| s)
    }
}

/// A case measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CaseScores {
    /// The case's name.
    pub case: String,
    /// Splats baked.
    pub splats: u64,
    /// Seconds of the curved bake.
    pub bake_seconds: f64,
    /// Image size.
    pub size: u32,
    /// Per view.
    pub views: Vec<ViewScores>,
}

impl CaseScores {
    /// Mean of `f` over the views for variant `v`.
    pub fn mean(&self, v: Variant, f: impl Fn(&Scores) -> f64) -> f64 {
        let xs: Vec<f64> = self.views.iter().filter_map(|w| w.of(v)).map(f).collect();
        xs.iter().sum::<f64>() / xs.len().max(1) as f64
    }

    /// Largest value of `f` over the views for variant `v`.
    pub fn max(&self, v: Variant, f: impl Fn(&Scores) -> f64) -> f64 {
        self.views
            .iter()
            .filter_map(|w| w.of(v))
            .map(f)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Bake `case` twice (curved, flat) into a temporary directory.
pub fn prepare(case: &Case) -> Result<Prepared, QualityError> {
    let dir = tempfile::tempdir().map_err(|source| QualityError::Io {
        path: std::env::temp_dir(),
        source,
    })?;
    let curved = dir.path().join(format!("{}-curved.osplat", case.name));
    let flat = dir.path().join(format!("{}-flat.osplat", case.name));
    let inputs = std::slice::from_ref(&case.points);
    let mut opts = case.bake.clone();
    opts.run.quiet = true;
    opts.recipe.flat = false;
    let t = Instant::now();
    let s = octasplat_bake::bake_files(inputs, &curved, &opts)?;
    let bake_seconds = t.elapsed().as_secs_f64();
    opts.recipe.flat = true;
    let sf = octasplat_bake::bake_files(inputs, &flat, &opts)?;
    if s.origin != sf.origin {
        return Err(QualityError::Inconsistent(format!(
            "{}: curved and flat bakes have different origins {:?} / {:?}",
            case.points.display(),
            s.origin,
            sf.origin
        )));
    }
    let file = octasplat_format::mmap::MappedFile::open(&curved).map_err(|source| {
        QualityError::Format {
            path: curved.clone(),
            source,
        }
    })?;
    let parsed = octasplat_format::SplatFile::parse(file.bytes()).map_err(|source| {
        QualityError::Format {
            path: curved.clone(),
            source,
        }
    })?;
    let origin = parsed.origin();
    let splat_count = parsed.splat_count();
    let mesh = case.mesh.to_local(origin);
    let (lo, hi) = mesh.bounds();
    let up = case.up.normalize();
    let front = (case.front - up * case.front.dot(up)).normalize();
    Ok(Prepared {
        _dir: dir,
        curved,
        flat,
        splats: splat_count,
        bake_seconds,
        mesh,
        bounds: (Vec3::from(lo), Vec3::from(hi)),
        up,
        front,
    })
}

impl Prepared {
    /// Cameras of `views` for square images, with their labels.
    pub fn cameras(&self, views: &ViewSet) -> Vec<(String, Camera)> {
        let right = self.front.cross(self.up);
        (0..views.count)
            .map(|i| {
                let az = if views.count == 1 {
                    0.0
                } else if views.azimuth_span_deg >= 360.0 {
                    360.0 * i as f32 / views.count as f32
                } else {
                    -0.5 * views.azimuth_span_deg
                        + views.azimuth_span_deg * i as f32 / (views.count - 1) as f32
                };
                let (a, e) = (az.to_radians(), views.elevation_deg.to_radians());
                let dir = (self.front * a.cos() + right * a.sin()) * e.cos() + self.up * e.sin();
                let cam = Camera::fit_from(self.bounds.0, self.bounds.1, 1.0, dir, self.up);
                (format!("az{:+04.0}", az), cam)
            })
            .collect()
    }

    /// Render every variant from every camera: `result[variant][view]`, in [`Variant::ALL`] order.
    pub fn render_all(
        &self,
        headless: &mut Headless,
        cameras: &[Camera],
        msaa: bool,
        normals: bool,
    ) -> Result<Vec<Vec<Renders>>, QualityError> {
        let style = |shading, half| Style {
            background: BACKGROUND,
            half_splats: half,
            msaa,
            shading,
        };
        let blank = |h: &Headless| {
            let (w, hh) = h.size();
            Image::filled(w, hh, [0, 0, 0, 255])
        };
        let m = &self.mesh;
        let mut out = Vec::new();
        let mut mesh_r = Vec::new();
        for cam in cameras {
            let lit = headless.render_mesh(
                &m.positions,
                &m.normals,
                &m.indices,
                cam,
                &style(Shading::Lit, false),
            )?;
            let nrm = if normals {
                headless.render_mesh(
                    &m.positions,
                    &m.normals,
                    &m.indices,
                    cam,
                    &style(Shading::WorldNormals, false),
                )?
            } else {
                blank(headless)
            };
            mesh_r.push(Renders { lit, normals: nrm });
        }
        out.push(mesh_r);
        for (path, halves) in [
            (&self.curved, &[false, true][..]),
            (&self.flat, &[false][..]),
        ] {
            // Level 0 (every input point's splat) whole, through the viewer users run.
            headless.load(path, LodOptions::level(0))?;
            for &half in halves {
                let mut rs = Vec::new();
                for cam in cameras {
                    let lit = headless.render(cam, &style(Shading::Lit, half))?;
                    let nrm = if normals {
                        headless.render(cam, &style(Shading::WorldNormals, half))?
                    } else {
                        blank(headless)
                    };
                    rs.push(Renders { lit, normals: nrm });
                }
                out.push(rs);
            }
        }
        // Order so far: mesh, curved, halved, flat; Variant::ALL has flat before halved.
        out.swap(2, 3);
        Ok(out)
    }
}

/// Bake, render and score a case.
pub fn measure(case: &Case, opts: &HarnessOptions) -> Result<(Prepared, CaseScores), QualityError> {
    let prepared = prepare(case)?;
    let mut headless = Headless::with_options(opts.size, opts.size, opts.gpu)?;
    let scores = measure_prepared(&prepared, case, &mut headless)?;
    Ok((prepared, scores))
}

/// Render and score an already prepared case with `headless`.
pub fn measure_prepared(
    prepared: &Prepared,
    case: &Case,
    headless: &mut Headless,
) -> Result<CaseScores, QualityError> {
    let cams = prepared.cameras(&case.views);
    let cameras: Vec<Camera> = cams.iter().map(|(_, c)| *c).collect();
    let renders = prepared.render_all(headless, &cameras, false, true)?;
    let views = cams
        .iter()
        .enumerate()
        .map(|(i, (label, _))| ViewScores {
            view: label.clone(),
            scores: Variant::SPLATS
                .iter()
                .map(|&v| {
                    let vi = Variant::ALL.iter().position(|&x| x == v).expect("variant");
                    (v, score(&renders[0][i], &renders[vi][i], BACKGROUND))
                })
                .collect(),
        })
        .collect();
    Ok(CaseScores {
        case: case.name.clone(),
        splats: prepared.splats,
        bake_seconds: prepared.bake_seconds,
        size: headless.size().0,
        views,
    })
}

/// The standard cases over `data` (the `../shared/data` directory): the
/// bunny against its zippered mesh, Igea against the mesh of its own
/// triangle strips, and the raw range scan `bun000` against the bunny's mesh.
pub fn standard_cases(data: &Path, bake: &BakeOptions) -> Result<Vec<Case>, QualityError> {
    Ok(vec![
        bunny(data, bake)?,
        igea(data, bake)?,
        raw_bunny(data, bake)?,
    ])
}

fn require(path: PathBuf) -> Result<PathBuf, QualityError> {
    if path.is_file() {
        Ok(path)
    } else {
        Err(QualityError::MissingData { path })
    }
}

/// The Stanford bunny: the paper's 34,834 points against `bun_zipper.ply`; six views around it.
pub fn bunny(data: &Path, bake: &BakeOptions) -> Result<Case, QualityError> {
    let mesh = Mesh::read_ply(&require(data.join("bunny/bun_zipper.ply"))?)?;
    let points = require(data.join("bunny/bunny_points_34834.ply"))?;
    Ok(stanford_case("bunny", points, mesh, 360.0, 20.0, bake))
}

/// Igea (134,345 points): its PLY's `tristrips` element is the reference mesh.
pub fn igea(data: &Path, bake: &BakeOptions) -> Result<Case, QualityError> {
    let path = require(data.join("igea/igea.ply"))?;
    let mesh = Mesh::read_ply(&path)?;
    Ok(stanford_case("igea", path, mesh, 360.0, 10.0, bake))
}

/// The raw range scan `bun000.ply` (one view of the bunny, scanner noise)
/// against the zippered mesh (same frame: `bun.conf` registers `bun000`
/// with the identity); six views within ±60° of the scanner's side (+z).
pub fn raw_bunny(data: &Path, bake: &BakeOptions) -> Result<Case, QualityError> {
    let mesh = Mesh::read_ply(&require(data.join("bunny/bun_zipper.ply"))?)?;
    let points = require(data.join("bunny/raw/bun000.ply"))?;
    Ok(stanford_case("bun000", points, mesh, 120.0, 10.0, bake))
}

/// A scan of the Stanford repository's frame (y up, seen from +z) with six views
/// spread over `azimuth_span_deg` at `elevation_deg`.
fn stanford_case(
    name: &str,
    points: PathBuf,
    mesh: Mesh,
    azimuth_span_deg: f32,
    elevation_deg: f32,
    bake: &BakeOptions,
) -> Case {
    Case {
        name: name.into(),
        points,
        mesh,
        up: Vec3::Y,
        front: Vec3::Z,
        views: ViewSet {
            count: 6,
            azimuth_span_deg,
            elevation_deg,
        },
        bake: bake.clone(),
    }
}
