//! ASTM E57 via the `e57` crate: every scan (`data3D` entry) of the file, each
//! with its pose applied; Cartesian or spherical coordinates (spherical are
//! converted to Cartesian in the scan frame before the pose); points whose
//! coordinate is flagged invalid or is only a direction (invalid state 1 or 2)
//! are skipped and counted.
//!
//! Viewpoints: a scan's scanner position is the origin of its local frame, so
//! its pose translation in file coordinates. It is recorded as the scan's
//! viewpoint when the scan is evidently a scan from one station: it has a pose
//! or spherical coordinates. A scan with neither (a converted mesh or a merged
//! cloud, like the libE57 reference bunny, whose local origin is just a point
//! below the model) records no viewpoint, so orientation falls back to the
//! viewpoint-free method instead of being pointed at an arbitrary origin.
//! The same scans record their scanner pose (the summary's `scanners`, the
//! baked file's metadata): the pose itself, in the file's coordinates, where
//! the points are after the pose is applied.
//!
//! Colour: normalized by the scan's colour limits to 0..1, then to 0..255. It is
//! kept only if every scan has colour; a point whose colour is flagged invalid
//! gets mid grey. Intensity is not turned into colour.
//!
//! Streaming: scan by scan through the crate's point iterator, in batches of at
//! most [`super::BATCH_POINTS`] that never span two scans (each batch carries
//! its scan's viewpoint).

use std::path::Path;

use e57::{CartesianCoordinate, E57Reader};

use super::{Emitter, FileSummary, InputError, ReadProgress, Sink, malformed};

pub(crate) fn stream(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let file = std::fs::File::open(path).map_err(|e| super::io_error(path, e))?;
    let file_len = file.metadata().map_err(|e| super::io_error(path, e))?.len();
    let e57_err = |what: &str, e: e57::Error| malformed(path, format!("E57 {what}: {e}"));
    let mut reader = E57Reader::new(std::io::BufReader::with_capacity(1 << 20, file))
        .map_err(|e| e57_err("file", e))?;
    let crs: Vec<super::CrsRecord> = reader
        .coordinate_metadata()
        .filter(|m| !m.trim().is_empty())
        .map(|m| super::CrsRecord {
            source: path.to_path_buf(),
            kind: "e57_coordinate_metadata".into(),
            value: m.to_owned(),
        })
        .into_iter()
        .collect();
    let scans = reader.pointclouds();
    let all_color = !scans.is_empty() && scans.iter().all(|s| s.has_color());
    let total: u64 = scans.iter().map(|s| s.records).sum();
    let mut sink = sink;
    let mut out = Emitter::new(&mut sink, all_color, false);
    out.reserve(total.min(file_len))?;
    let mut done = 0u64;
    let mut scanners = Vec::new();
    for (si, scan) in scans.iter().enumerate() {
        let name = scan.name.clone().unwrap_or_else(|| format!("#{si}"));
        if let Some(t) = &scan.transform {
            let (q, v) = (&t.rotation, &t.translation);
            let fields = [
                ("rotation.w", q.w),
                ("rotation.x", q.x),
                ("rotation.y", q.y),
                ("rotation.z", q.z),
                ("translation.x", v.x),
                ("translation.y", v.y),
                ("translation.z", v.z),
            ];
            if let Some((field, value)) = fields.iter().find(|(_, v)| !v.is_finite()) {
                return Err(malformed(
                    path,
                    format!("E57 scan {name}: pose {field} is {value}, expected a finite number"),
                ));
            }
        }
        let station = scan.transform.is_some() || scan.has_spherical();
        let viewpoint = station.then(|| {
            let t = scan.transform.clone().unwrap_or_default().translation;
            [t.x, t.y, t.z]
        });
        if station {
            scanners.push(scanner_pose(path, &name, scan.transform.as_ref())?);
        }
        out.begin_segment(u32::try_from(si).unwrap_or(u32::MAX), viewpoint)?;
        let mut iter = reader
            .pointcloud_simple(scan)
            .map_err(|e| e57_err(&format!("scan {name}"), e))?;
        iter.apply_pose(true);
        iter.spherical_to_cartesian(true);
        iter.intensity_to_color(false);
        iter.normalize_color(true);
        for (i, p) in iter.enumerate() {
            let p = p.map_err(|e| e57_err(&format!("scan {name} point {i}"), e))?;
            match p.cartesian {
                CartesianCoordinate::Valid { x, y, z } => {
                    let c = all_color.then(|| match &p.color {
                        Some(c) => [ch(c.red), ch(c.green), ch(c.blue), 255],
                        None => [128, 128, 128, 255],
                    });
                    out.push([x, y, z], c)?;
                }
                _ => out.skip(1),
            }
            if i % (1 << 18) == 0 {
                progress(done + i as u64, total);
            }
        }
        done += scan.records;
        progress(done, total);
    }
    let mut summary = out.finish()?;
    summary.crs = crs;
    summary.scanners = scanners;
    Ok(summary)
}

/// The scanner pose of a station scan: its pose (the identity when it has
/// none), the quaternion normalized; the points are read with this pose
/// applied, so it is in their (world) frame.
fn scanner_pose(
    path: &Path,
    name: &str,
    transform: Option<&e57::Transform>,
) -> Result<super::ScannerPose, InputError> {
    let t = transform.cloned().unwrap_or_default();
    let (q, v) = (&t.rotation, &t.translation);
    let q = [q.w, q.x, q.y, q.z];
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(norm.is_finite() && norm > 1e-12) {
        return Err(malformed(
            path,
            format!(
                "E57 scan {name}: pose rotation has length {norm}, which cannot be normalized \
                 to a rotation"
            ),
        ));
    }
    Ok(super::ScannerPose {
        source: path.to_path_buf(),
        position: [v.x, v.y, v.z],
        rotation: q.map(|c| c / norm),
    })
}

#[inline]
fn ch(v: f32) -> u8 {
    if v.is_nan() {
        0
    } else {
        (v * 255.0).round().clamp(0.0, 255.0) as u8
    }
}
