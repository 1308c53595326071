//! LAS 1.0-1.4 and LAZ (including COPC files, read as plain LAZ) via the `las` crate.
//!
//! Coordinates are the scaled integers decoded in f64 (`raw * scale + offset`),
//! so georeferenced files with large offsets keep their full precision here.
//! Colour: LAS stores 16-bit RGB. It is mapped to 8 bits with `>> 8`, except
//! when every value in the file is <= 255 (software that writes 8-bit colour
//! into the 16-bit fields), in which case the values are kept as they are.

use std::path::Path;

use super::{InputError, PointCloud, Points, ReadProgress, malformed};

/// Points decoded per `fill_points` call.
const BATCH: u64 = 1 << 20;

pub(crate) fn read(path: &Path, progress: ReadProgress<'_>) -> Result<PointCloud, InputError> {
    let file = std::fs::File::open(path).map_err(|e| super::io_error(path, e))?;
    // Reserve by the declared count, but never more than the file could hold
    // (a corrupt header must not drive a huge allocation).
    let file_len = file.metadata().map_err(|e| super::io_error(path, e))?.len();
    let las_err = |e: las::Error| malformed(path, format!("not a valid LAS/LAZ file: {e}"));
    check_length(path, &file, file_len)?;
    let mut reader =
        las::Reader::new(std::io::BufReader::with_capacity(1 << 20, file)).map_err(las_err)?;
    let header = reader.header();
    let crs = crs_records(path, header);
    let total = header.number_of_points();
    let has_color = header.point_format().has_color;
    let reserve = total.min(file_len) as usize;
    let mut points = Points::with_capacity(reserve, false);
    let mut rgb16: Vec<[u16; 3]> = Vec::new();
    if has_color {
        rgb16.reserve(reserve);
    }
    let mut lidar = super::LidarAttributes::default();
    let mut batch = las::PointDataBuilder::new().for_header(header).build();
    let mut done = 0u64;
    while done < total {
        let n = reader
            .fill_points(BATCH.min(total - done), &mut batch)
            .map_err(|e| {
                let upto = done + BATCH.min(total - done);
                malformed(path, format!("LAS/LAZ points {done}..{upto}: {e}"))
            })?;
        if n == 0 {
            return Err(malformed(
                path,
                format!(
                    "truncated: the header declares {total} points but the data ends after {done}"
                ),
            ));
        }
        let before = points.positions.len();
        let attrs = batch
            .intensity()
            .zip(batch.classification())
            .zip(batch.return_number());
        for (((x, y), z), ((i, c), r)) in batch.x().zip(batch.y()).zip(batch.z()).zip(attrs) {
            // Kept with the kept (finite) positions, as the colours below.
            if x.is_finite() && y.is_finite() && z.is_finite() {
                lidar.intensity.push(i);
                lidar.classification.push(c);
                lidar.return_number.push(r);
            }
            points.push([x, y, z], None);
        }
        if has_color && let Some(rgb) = batch.rgb() {
            // Keep colours aligned with the kept (finite) positions. LAS coordinates
            // are scaled integers, so they are always finite unless the header's
            // scale/offset are not; then drop colours of the skipped points too.
            if points.positions.len() - before == n as usize {
                rgb16.extend(rgb.map(|(r, g, b)| [r, g, b]));
            } else {
                for (((x, y), z), (r, g, b)) in batch.x().zip(batch.y()).zip(batch.z()).zip(rgb) {
                    if x.is_finite() && y.is_finite() && z.is_finite() {
                        rgb16.push([r, g, b]);
                    }
                }
            }
        }
        done += n;
        progress(done, total);
    }
    let mut cloud = points.into_cloud(false);
    if has_color {
        cloud.colors = Some(rgb16_to_rgba8(&rgb16));
    }
    debug_assert_eq!(lidar.intensity.len(), cloud.positions.len());
    cloud.lidar = Some(lidar);
    cloud.crs = crs;
    Ok(cloud)
}

/// The `LASF_Projection` records of the header (VLRs and EVLRs): OGC WKT (2112)
/// and GeoTIFF keys, doubles and ASCII parameters (34735–34737), kept verbatim.
fn crs_records(path: &Path, header: &las::Header) -> Vec<super::CrsRecord> {
    let text = |d: &[u8]| String::from_utf8_lossy(d).trim_end_matches('\0').to_owned();
    let hex = |d: &[u8]| d.iter().map(|b| format!("{b:02x}")).collect::<String>();
    header
        .vlrs()
        .iter()
        .chain(header.evlrs())
        .filter(|v| v.user_id.trim_end_matches('\0') == "LASF_Projection")
        .filter_map(|v| {
            let (kind, value) = match v.record_id {
                2112 => ("ogc_wkt".to_owned(), text(&v.data)),
                34735 | 34736 => (format!("geotiff_{}", v.record_id), hex(&v.data)),
                34737 => ("geotiff_34737".to_owned(), text(&v.data)),
                _ => return None,
            };
            Some(super::CrsRecord {
                source: path.to_path_buf(),
                kind,
                value,
            })
        })
        .collect()
}

/// Reject a truncated file up front with a message saying so: the `las` crate only
/// reports the end of the data as an I/O error ("failed to fill whole buffer").
///
/// An uncompressed file must hold `offset_to_point_data + points × record_length`
/// bytes. A LAZ file starts its point data with the byte offset of its chunk table
/// (written at the end): that table must lie inside the file. A header that does
/// not even parse is left to `las::Reader` to describe.
fn check_length(path: &Path, file: &std::fs::File, file_len: u64) -> Result<(), InputError> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = file;
    let Ok(raw) = las::raw::Header::read_from(&mut f) else {
        f.seek(SeekFrom::Start(0))
            .map_err(|e| super::io_error(path, e))?;
        return Ok(());
    };
    let points = raw
        .large_file
        .map(|l| l.number_of_point_records)
        .unwrap_or(u64::from(raw.number_of_point_records));
    let start = u64::from(raw.offset_to_point_data);
    let compressed = las::point::Format::new(raw.point_data_record_format)
        .map(|f| f.is_compressed)
        .unwrap_or(false);
    let kind = if compressed {
        "LAZ (compressed LAS)"
    } else {
        "LAS"
    };
    let truncated = |what: String| Err(malformed(path, format!("truncated {kind} file: {what}")));
    if !compressed {
        let need =
            start.saturating_add(points.saturating_mul(u64::from(raw.point_data_record_length)));
        if file_len < need {
            let whole =
                file_len.saturating_sub(start) / u64::from(raw.point_data_record_length.max(1));
            return truncated(format!(
                "the header declares {points} points of {} bytes from byte {start} ({need} bytes in all), \
                 but the file has {file_len} bytes ({whole} whole points)",
                raw.point_data_record_length
            ));
        }
    } else if points > 0 {
        if file_len < start + 8 {
            return truncated(format!(
                "the point data should start at byte {start}, but the file has {file_len} bytes"
            ));
        }
        f.seek(SeekFrom::Start(start))
            .map_err(|e| super::io_error(path, e))?;
        let mut b = [0u8; 8];
        f.read_exact(&mut b).map_err(|e| super::io_error(path, e))?;
        let table = i64::from_le_bytes(b);
        // -1 (or 0): no chunk table offset written (a streamed file); nothing to check.
        if table > 0 && (table as u64).saturating_add(8) > file_len {
            return truncated(format!(
                "the chunk table should be at byte {table}, past the end of the file ({file_len} bytes)"
            ));
        }
    }
    f.seek(SeekFrom::Start(0))
        .map_err(|e| super::io_error(path, e))?;
    Ok(())
}

/// 16-bit LAS RGB to RGBA8: `>> 8`, unless every channel is <= 255 (8-bit data
/// stored in the 16-bit fields), then kept as is.
pub(crate) fn rgb16_to_rgba8(rgb: &[[u16; 3]]) -> Vec<[u8; 4]> {
    let eight_bit = rgb.iter().all(|c| c.iter().all(|&v| v <= 255));
    let shift = if eight_bit { 0 } else { 8 };
    rgb.iter()
        .map(|c| {
            [
                (c[0] >> shift) as u8,
                (c[1] >> shift) as u8,
                (c[2] >> shift) as u8,
                255,
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_depth_detection() {
        assert_eq!(rgb16_to_rgba8(&[[255, 0, 17]]), vec![[255, 0, 17, 255]]);
        assert_eq!(
            rgb16_to_rgba8(&[[65535, 256, 17], [0, 0, 0]]),
            vec![[255, 1, 0, 255], [0, 0, 0, 255]]
        );
    }
}
