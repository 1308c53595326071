//! LAS 1.0-1.4 and LAZ (including COPC files, read as plain LAZ) via the `las` crate.
//!
//! Coordinates are the scaled integers decoded in f64 (`raw * scale + offset`),
//! so georeferenced files with large offsets keep their full precision here.
//! Colour: LAS stores 16-bit RGB. It is mapped to 8 bits with `>> 8`, except
//! when every value in the file is <= 255 (software that writes 8-bit colour
//! into the 16-bit fields), in which case the values are kept as they are.
//!
//! Streaming: `fill_points` batches of at most [`super::BATCH_POINTS`] points
//! (64 MiB of records); with laz-parallel the chunks of a batch decompress in
//! parallel. A file with colour is read twice when needed for the colour rule:
//! a first pass looks for a value above 255 and stops at the first one (in the
//! first batch for real 16-bit colour), so only 8-bit-in-16-bit files are
//! decoded twice in full.

use std::path::Path;

use super::{Emitter, FileSummary, InputError, ReadProgress, Sink, malformed};

/// Points decoded per `fill_points` call.
const BATCH: u64 = 1 << 20;

/// Raw record bytes decoded per `fill_points` call, at most.
const BATCH_BYTES: u64 = 64 << 20;

pub(crate) fn stream(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    // The crates have panicked on corrupt input (see `check_layout`); what the checks do
    // not foresee must still become an error naming the file, not a crash. rayon
    // re-raises a panic of the parallel LAZ decoder on this thread, so one guard covers it.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        stream_checked(path, progress, sink)
    })) {
        Ok(r) => r,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(malformed(
                path,
                format!("corrupt LAS/LAZ file: the las/laz decoder failed ({what})"),
            ))
        }
    }
}

/// An open LAS/LAZ file: the reader and what its header says.
struct Opened {
    reader: las::Reader,
    total: u64,
    has_color: bool,
    compressed: bool,
    batch_points: u64,
    batch: las::PointData,
}

fn open(path: &Path) -> Result<(Opened, u64, Vec<super::CrsRecord>), InputError> {
    let file = std::fs::File::open(path).map_err(|e| super::io_error(path, e))?;
    let file_len = file.metadata().map_err(|e| super::io_error(path, e))?.len();
    let las_err = |e: las::Error| malformed(path, format!("not a valid LAS/LAZ file: {e}"));
    check_layout(path, &file, file_len)?;
    let reader =
        las::Reader::new(std::io::BufReader::with_capacity(1 << 20, file)).map_err(las_err)?;
    let header = reader.header();
    let crs = crs_records(path, header);
    let total = header.number_of_points();
    let has_color = header.point_format().has_color;
    // At most BATCH_BYTES of raw records per call, whatever the record length says.
    let record = u64::from(header.point_format().len()).max(1);
    let batch_points = BATCH.min((BATCH_BYTES / record).max(1));
    let compressed = header.point_format().is_compressed;
    let batch = las::PointDataBuilder::new().for_header(header).build();
    Ok((
        Opened {
            reader,
            total,
            has_color,
            compressed,
            batch_points,
            batch,
        },
        file_len,
        crs,
    ))
}

impl Opened {
    /// Decode the next batch (`done` points decoded so far); the number decoded.
    fn fill(&mut self, path: &Path, done: u64) -> Result<u64, InputError> {
        let (total, compressed) = (self.total, self.compressed);
        let want = self.batch_points.min(total - done);
        let n = self.reader.fill_points(want, &mut self.batch).map_err(|e| {
            let upto = done + want;
            let eof = matches!(&e, las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof)
                || e.to_string().contains("no chunks available")
                || e.to_string().contains("failed to fill whole buffer");
            if compressed && eof {
                malformed(
                    path,
                    format!(
                        "LAZ point data ends before point {upto}: the header declares {total} \
                         points (point count wrong, or the file is truncated)"
                    ),
                )
            } else {
                malformed(path, format!("LAS/LAZ points {done}..{upto}: {e}"))
            }
        })?;
        if n == 0 {
            return Err(malformed(
                path,
                format!(
                    "truncated: the header declares {total} points but the data ends after {done}"
                ),
            ));
        }
        Ok(n)
    }
}

/// Whether every RGB value of the kept (finite) points is <= 255: a first pass
/// over the file, which stops at the first larger value (usually in the first
/// batch: real 16-bit colour). `None` when the pass meets an error (the second
/// pass reports it at the same point).
fn colour_is_eight_bit(path: &Path) -> Option<bool> {
    let (mut f, _, _) = open(path).ok()?;
    // Small batches first (one LAZ chunk is 50 000 points), so that real 16-bit
    // colour costs little of a second decode.
    let full = f.batch_points;
    f.batch_points = full.min(1 << 16);
    let mut done = 0u64;
    while done < f.total {
        let n = f.fill(path, done).ok()?;
        f.batch_points = (f.batch_points * 2).min(full);
        if let Some(rgb) = f.batch.rgb() {
            let b = &f.batch;
            for (((x, y), z), (r, g, bl)) in b.x().zip(b.y()).zip(b.z()).zip(rgb) {
                if x.is_finite() && y.is_finite() && z.is_finite() && r.max(g).max(bl) > 255 {
                    return Some(false);
                }
            }
        }
        done += n;
    }
    Some(true)
}

fn stream_checked(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let (mut f, file_len, crs) = open(path)?;
    let total = f.total;
    let has_color = f.has_color;
    // 16-bit colour is mapped with `>> 8` unless every value is <= 255.
    let shift = if has_color && total > 0 && colour_is_eight_bit(path) == Some(false) {
        8
    } else {
        0
    };
    let mut sink = sink;
    let mut out = Emitter::new(&mut sink, has_color, true);
    // Reserve by the declared count, but never more than the file could hold
    // (a corrupt header must not drive a huge allocation).
    out.reserve(total.min(file_len))?;
    let mut done = 0u64;
    while done < total {
        let n = f.fill(path, done)?;
        let b = &f.batch;
        let attrs = b.intensity().zip(b.classification()).zip(b.return_number());
        let xyz = b.x().zip(b.y()).zip(b.z());
        match b.rgb().filter(|_| has_color) {
            Some(rgb) => {
                for ((((x, y), z), ((i, c), r)), (cr, cg, cb)) in xyz.zip(attrs).zip(rgb) {
                    let col = [
                        (cr >> shift) as u8,
                        (cg >> shift) as u8,
                        (cb >> shift) as u8,
                        255,
                    ];
                    out.push_lidar([x, y, z], Some(col), (i, c, r))?;
                }
            }
            None => {
                for (((x, y), z), ((i, c), r)) in xyz.zip(attrs) {
                    out.push_lidar([x, y, z], None, (i, c, r))?;
                }
            }
        }
        done += n;
        progress(done, total);
    }
    let mut summary = out.finish()?;
    summary.crs = crs;
    Ok(summary)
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

/// Largest decoded buffer one LAZ chunk may need (points × record bytes). Real files
/// use 50 000-point chunks of a few dozen bytes each (a few MB); a header asking for
/// more is corrupt, and must not drive the crates into a huge allocation.
const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Check the header's layout against the file before the `las`/`laz` crates see it,
/// so that a few lying bytes give an error naming the field instead of a panic, an
/// abort on a huge allocation, or an I/O error without context ("failed to fill
/// whole buffer", "Invalid argument"):
///
/// - the header, every VLR and the point data start lie inside the file, in order;
/// - an uncompressed file holds `offset_to_point_data + points × record_length` bytes;
/// - the first EVLR (the crate reads it whole into memory) lies inside the file;
/// - a LAZ file has its `laszip encoded` VLR, a sane chunk size, and a chunk table
///   inside the file whose chunk count, chunk sizes and byte counts fit the file.
///
/// A header that does not even parse is left to `las::Reader` to describe.
fn check_layout(path: &Path, file: &std::fs::File, file_len: u64) -> Result<(), InputError> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = file;
    let io = |e| super::io_error(path, e);
    let raw = las::raw::Header::read_from(&mut f);
    f.seek(SeekFrom::Start(0)).map_err(io)?;
    let Ok(raw) = raw else {
        return Ok(());
    };
    let points = raw
        .large_file
        .map(|l| l.number_of_point_records)
        .unwrap_or(u64::from(raw.number_of_point_records));
    let start = u64::from(raw.offset_to_point_data);
    let record = u64::from(raw.point_data_record_length);
    let compressed = las::point::Format::new(raw.point_data_record_format)
        .map(|f| f.is_compressed)
        .unwrap_or(false);
    let kind = if compressed {
        "LAZ (compressed LAS)"
    } else {
        "LAS"
    };
    let bad = |what: String| Err(malformed(path, format!("{kind} header: {what}")));
    let truncated = |what: String| Err(malformed(path, format!("truncated {kind} file: {what}")));
    let header_size = u64::from(raw.header_size);
    if start < header_size || start > file_len {
        return bad(format!(
            "offset_to_point_data is {start}, expected between the header size {header_size} \
             and the file size {file_len}"
        ));
    }
    // Walk the VLRs (54-byte header each, u16 payload length) up to the point data.
    let mut at = header_size;
    let mut laszip: Option<Vec<u8>> = None;
    for i in 0..raw.number_of_variable_length_records {
        if at + 54 > start {
            return bad(format!(
                "number_of_variable_length_records is {}, but VLR {i} at byte {at} would run \
                 past the point data start {start}",
                raw.number_of_variable_length_records
            ));
        }
        f.seek(SeekFrom::Start(at)).map_err(io)?;
        let mut h = [0u8; 54];
        f.read_exact(&mut h).map_err(io)?;
        let len = u64::from(u16::from_le_bytes([h[20], h[21]]));
        if at + 54 + len > start {
            return bad(format!(
                "VLR {i} at byte {at} has a record length of {len}, running past the point data \
                 start {start}"
            ));
        }
        let user = &h[2..18];
        let id = u16::from_le_bytes([h[18], h[19]]);
        if user.starts_with(b"laszip encoded") && id == 22204 {
            let mut d = vec![0u8; len as usize];
            f.read_exact(&mut d).map_err(io)?;
            laszip = Some(d);
        }
        at += 54 + len;
    }
    let Some(data_bytes) = points.checked_mul(record) else {
        return bad(format!(
            "{points} points of {record} bytes overflow a 64-bit size (the point count is wrong)"
        ));
    };
    if !compressed {
        let need = start.saturating_add(data_bytes);
        if file_len < need {
            let whole = file_len.saturating_sub(start) / record.max(1);
            return truncated(format!(
                "the header declares {points} points of {record} bytes from byte {start} \
                 ({need} bytes in all), but the file has {file_len} bytes ({whole} whole points)"
            ));
        }
    }
    if let Some(evlr) = raw.evlr {
        let s = evlr.start_of_first_evlr;
        if s.checked_add(60).is_none_or(|e| e > file_len) {
            return bad(format!(
                "start_of_first_evlr is {s} ({} EVLRs), but the file has {file_len} bytes",
                evlr.number_of_evlrs
            ));
        }
        f.seek(SeekFrom::Start(s + 20)).map_err(io)?;
        let mut b = [0u8; 8];
        f.read_exact(&mut b).map_err(io)?;
        let len = u64::from_le_bytes(b);
        if len > file_len - s - 60 {
            return bad(format!(
                "the EVLR at byte {s} declares {len} bytes of data, but only {} bytes follow it \
                 in the file",
                file_len - s - 60
            ));
        }
    }
    if compressed {
        check_laz(path, f, file_len, start, points, record, laszip.as_deref())?;
    }
    f.seek(SeekFrom::Start(0)).map_err(io)?;
    Ok(())
}

/// The LAZ part of [`check_layout`]: the `laszip encoded` VLR and the chunk table.
fn check_laz(
    path: &Path,
    mut f: &std::fs::File,
    file_len: u64,
    start: u64,
    points: u64,
    record: u64,
    laszip: Option<&[u8]>,
) -> Result<(), InputError> {
    use std::io::{Read, Seek, SeekFrom};
    let io = |e| super::io_error(path, e);
    let bad = |what: String| {
        Err(malformed(
            path,
            format!("LAZ (compressed LAS) file: {what}"),
        ))
    };
    let Some(vlr) = laszip else {
        return bad(
            "the point format says compressed, but there is no `laszip encoded` VLR \
                    (user id \"laszip encoded\", record id 22204)"
                .into(),
        );
    };
    let vlr = match laz::LazVlr::from_buffer(vlr) {
        Ok(v) => v,
        Err(e) => return bad(format!("the `laszip encoded` VLR is corrupt: {e}")),
    };
    // The decoder writes records of the VLR's item sizes into buffers of the header's
    // record length: they must agree (laz asserts it, and divides by the item size).
    let item_bytes = vlr.items_size();
    if item_bytes == 0 || item_bytes != record {
        return bad(format!(
            "the `laszip encoded` VLR's items make {item_bytes}-byte records, but the header's \
             point_data_record_length is {record}"
        ));
    }
    let variable = vlr.uses_variable_size_chunks();
    if !variable && u64::from(vlr.chunk_size()).saturating_mul(item_bytes) > MAX_CHUNK_BYTES {
        return bad(format!(
            "the `laszip encoded` VLR's chunk size is {} points of {item_bytes} bytes, more than \
             the {MAX_CHUNK_BYTES}-byte limit (corrupt VLR)",
            vlr.chunk_size()
        ));
    }
    if points == 0 {
        return Ok(());
    }
    if file_len < start + 8 {
        return bad(format!(
            "truncated: the point data should start at byte {start}, but the file has {file_len} bytes"
        ));
    }
    let mut b = [0u8; 8];
    f.seek(SeekFrom::Start(start)).map_err(io)?;
    f.read_exact(&mut b).map_err(io)?;
    let mut table = i64::from_le_bytes(b);
    if table <= start as i64 {
        // Not updated by a streaming writer: laz then looks in the file's last 8 bytes.
        f.seek(SeekFrom::Start(file_len - 8)).map_err(io)?;
        f.read_exact(&mut b).map_err(io)?;
        table = i64::from_le_bytes(b);
        if table <= start as i64 {
            return bad(format!(
                "no chunk table: its offset at byte {start} (and in the last 8 bytes) is {table}"
            ));
        }
    }
    let table = table as u64;
    if table.saturating_add(8) > file_len {
        return bad(format!(
            "truncated or corrupt: the chunk table should be at byte {table}, past the end of \
             the file ({file_len} bytes)"
        ));
    }
    f.seek(SeekFrom::Start(table + 4)).map_err(io)?;
    let mut c = [0u8; 4];
    f.read_exact(&mut c).map_err(io)?;
    let chunks = u64::from(u32::from_le_bytes(c));
    // Every chunk holds at least one point and one byte of the data before the table.
    let room = table - start - 8;
    if chunks > points || chunks > room {
        return bad(format!(
            "the chunk table at byte {table} declares {chunks} chunks, but the file has \
             {points} points and {room} bytes of compressed data"
        ));
    }
    f.seek(SeekFrom::Start(table)).map_err(io)?;
    let entries = match laz::laszip::ChunkTable::read(&mut std::io::BufReader::new(f), variable) {
        Ok(t) => t,
        Err(e) => return bad(format!("the chunk table at byte {table} is corrupt: {e}")),
    };
    let mut bytes = 0u64;
    for (i, e) in entries.as_ref().iter().enumerate() {
        bytes = bytes.saturating_add(e.byte_count);
        if variable && e.point_count.saturating_mul(item_bytes) > MAX_CHUNK_BYTES {
            return bad(format!(
                "chunk {i} declares {} points of {item_bytes} bytes, more than the \
                 {MAX_CHUNK_BYTES}-byte limit (corrupt chunk table)",
                e.point_count
            ));
        }
    }
    // The points the chunks can hold; fewer than the header declares would make laz
    // decode past its table (a wrapping size, then "capacity overflow").
    let capacity = if variable {
        entries
            .as_ref()
            .iter()
            .fold(0u64, |a, e| a.saturating_add(e.point_count))
    } else {
        chunks.saturating_mul(u64::from(vlr.chunk_size()))
    };
    if capacity < points {
        return bad(format!(
            "the header declares {points} points, but its chunk table ({chunks} chunks at byte \
             {table}) holds at most {capacity} (point count or chunk table wrong, or the file \
             is truncated)"
        ));
    }
    if bytes > room {
        return bad(format!(
            "the chunk table declares {bytes} bytes of compressed chunks, but only {room} bytes \
             lie between the point data start and the chunk table"
        ));
    }
    Ok(())
}
