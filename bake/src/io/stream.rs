//! The streaming interface shared by every reader: [`Batch`], [`FileSummary`],
//! [`stream`], and the [`Emitter`] the readers push their points into; [`read`]
//! (super) is [`stream`] collecting the batches.

use std::path::Path;

use super::{
    CrsRecord, InputError, InputFormat, LidarAttributes, PointCloud, Points, ReadProgress,
};

/// At most this many points per batch handed to a streaming sink.
pub const BATCH_POINTS: usize = 1 << 20;

/// One batch of points from a streaming reader (at most BATCH_POINTS).
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// f64 world positions; only finite points (invalid ones are counted in the FileSummary, never passed on).
    pub positions: Vec<[f64; 3]>,
    /// Per-point RGBA8, Some for every batch of a file that has colour, None for every batch of one that has none.
    pub colors: Option<Vec<[u8; 4]>>,
    /// Per-point lidar attributes (LAS/LAZ), Some for every batch of a lidar file.
    pub lidar: Option<LidarAttributes>,
    /// The scanner position (world) of every point of this batch, when the file gives one
    /// (an E57 scan's pose translation as today's reader records it, a non-default PCD VIEWPOINT).
    pub viewpoint: Option<[f64; 3]>,
}

/// What a streaming read found, returned after the last batch.
#[derive(Clone, Debug, Default)]
pub struct FileSummary {
    /// Points passed to the sink.
    pub points: u64,
    /// Points skipped as invalid (NaN/Inf, or flagged invalid by the format).
    pub skipped_invalid: u64,
    /// Whether the batches carried colour.
    pub has_color: bool,
    /// Whether the batches carried lidar attributes.
    pub has_lidar: bool,
    /// CRS records, as PointCloud::crs has them today.
    pub crs: Vec<CrsRecord>,
    /// Scanner poses, as PointCloud::scanners has them.
    pub scanners: Vec<super::ScannerPose>,
}

/// Stream one file in batches to `sink`, in file order, without holding the file in memory.
/// Same checks and errors as `read` (format sniffing, non-regular files refused, every hostile-input check).
/// An error from `sink` stops the read and is returned as is.
///
/// Batches are never empty. The memory each reader needs is described in the
/// [module docs](super): a few batches, except PCD `binary_compressed`.
pub fn stream(
    path: &Path,
    format: Option<InputFormat>,
    progress: ReadProgress<'_>,
    sink: &mut dyn FnMut(Batch) -> Result<(), InputError>,
) -> Result<FileSummary, InputError> {
    super::stream_events(path, format, progress, &mut |ev| match ev {
        Event::Batch { batch, .. } if !batch.positions.is_empty() => sink(batch),
        _ => Ok(()),
    })
}

/// What a reader tells its sink: the batches, and hints for [`super::read`].
pub(crate) enum Event {
    /// About this many points follow (the declared count, capped by the file size).
    Reserve(u64),
    /// A batch; `segment` numbers the viewpoint groups (E57 scans), so that two
    /// scans with the same pose translation keep two viewpoints. A batch may be
    /// empty: a scan with a viewpoint but no valid points still records it.
    Batch { batch: Batch, segment: u32 },
}

/// The sink of a reader.
pub(crate) type Sink<'a> = &'a mut dyn FnMut(Event) -> Result<(), InputError>;

/// Collects a reader's points into batches of at most [`BATCH_POINTS`] and
/// hands them to the sink; counts what it passes on and skips.
pub(crate) struct Emitter<'a, 'b> {
    sink: &'a mut Sink<'b>,
    cur: Points,
    lidar: Option<LidarAttributes>,
    has_color: bool,
    segment: u32,
    viewpoint: Option<[f64; 3]>,
    emitted_in_segment: bool,
    summary: FileSummary,
}

impl<'a, 'b> Emitter<'a, 'b> {
    pub(crate) fn new(sink: &'a mut Sink<'b>, has_color: bool, has_lidar: bool) -> Self {
        Emitter {
            sink,
            cur: Points::default(),
            lidar: has_lidar.then(LidarAttributes::default),
            has_color,
            segment: 0,
            viewpoint: None,
            emitted_in_segment: false,
            summary: FileSummary {
                has_color,
                has_lidar,
                ..FileSummary::default()
            },
        }
    }

    /// Pass a size hint on to the sink.
    pub(crate) fn reserve(&mut self, n: u64) -> Result<(), InputError> {
        (self.sink)(Event::Reserve(n))
    }

    /// The following points have this viewpoint (and are segment `segment`).
    pub(crate) fn begin_segment(
        &mut self,
        segment: u32,
        viewpoint: Option<[f64; 3]>,
    ) -> Result<(), InputError> {
        self.end_segment()?;
        self.segment = segment;
        self.viewpoint = viewpoint;
        self.emitted_in_segment = false;
        Ok(())
    }

    /// Hand the points collected so far to the sink; a segment with a viewpoint
    /// and no point sends an empty batch, so its viewpoint is still known.
    pub(crate) fn end_segment(&mut self) -> Result<(), InputError> {
        if !self.cur.positions.is_empty() || (self.viewpoint.is_some() && !self.emitted_in_segment)
        {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), InputError> {
        let p = std::mem::take(&mut self.cur);
        let n = p.positions.len() as u64;
        self.summary.points += n;
        self.emitted_in_segment = true;
        let batch = Batch {
            positions: p.positions,
            colors: self.has_color.then_some(p.colors),
            lidar: self.lidar.as_mut().map(std::mem::take),
            viewpoint: self.viewpoint,
        };
        (self.sink)(Event::Batch {
            batch,
            segment: self.segment,
        })
    }

    /// Count `n` invalid points.
    #[inline]
    pub(crate) fn skip(&mut self, n: u64) {
        self.summary.skipped_invalid += n;
    }

    /// Give the batch being made its full capacity, once: batches are then made
    /// in place, without reallocation (whose copies and freed blocks of odd
    /// sizes would make the allocator's heap grow with the file).
    #[inline]
    fn ready(&mut self) {
        if self.cur.positions.capacity() == 0 {
            self.cur.positions.reserve_exact(BATCH_POINTS);
            if self.has_color {
                self.cur.colors.reserve_exact(BATCH_POINTS);
            }
            if let Some(l) = self.lidar.as_mut() {
                l.intensity.reserve_exact(BATCH_POINTS);
                l.classification.reserve_exact(BATCH_POINTS);
                l.return_number.reserve_exact(BATCH_POINTS);
            }
        }
    }

    /// One point: kept if finite (with its colour, when the file has colour), else counted.
    #[inline]
    pub(crate) fn push(&mut self, p: [f64; 3], color: Option<[u8; 4]>) -> Result<(), InputError> {
        if p.iter().all(|c| c.is_finite()) {
            self.ready();
            self.cur.positions.push(p);
            if self.has_color {
                self.cur.colors.push(color.unwrap_or([0, 0, 0, 255]));
            }
            if self.cur.positions.len() >= BATCH_POINTS {
                self.flush()?;
            }
        } else {
            self.summary.skipped_invalid += 1;
        }
        Ok(())
    }

    /// One point with lidar attributes (LAS/LAZ).
    #[inline]
    pub(crate) fn push_lidar(
        &mut self,
        p: [f64; 3],
        color: Option<[u8; 4]>,
        attrs: (u16, u8, u8),
    ) -> Result<(), InputError> {
        if p.iter().all(|c| c.is_finite()) {
            self.ready();
            if let Some(l) = self.lidar.as_mut() {
                l.intensity.push(attrs.0);
                l.classification.push(attrs.1);
                l.return_number.push(attrs.2);
            }
        }
        self.push(p, color)
    }

    /// Points decoded in bulk (already filtered: `skipped` counted, colours
    /// present when the file has colour), copied into batches.
    pub(crate) fn extend(&mut self, pts: Points) -> Result<(), InputError> {
        debug_assert!(self.lidar.is_none());
        self.summary.skipped_invalid += pts.skipped;
        if self.has_color {
            debug_assert_eq!(pts.colors.len(), pts.positions.len());
        }
        let mut at = 0;
        while at < pts.positions.len() {
            self.ready();
            let room = BATCH_POINTS - self.cur.positions.len();
            let end = (at + room).min(pts.positions.len());
            self.cur
                .positions
                .extend_from_slice(&pts.positions[at..end]);
            if self.has_color {
                self.cur.colors.extend_from_slice(&pts.colors[at..end]);
            }
            at = end;
            if self.cur.positions.len() >= BATCH_POINTS {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Send what is left; the summary (CRS records to be filled in by the reader).
    pub(crate) fn finish(mut self) -> Result<FileSummary, InputError> {
        self.end_segment()?;
        Ok(self.summary)
    }
}

/// [`super::read`]: stream one file and collect its batches into a cloud.
pub(crate) fn read_via_stream(
    path: &Path,
    format: Option<InputFormat>,
    progress: ReadProgress<'_>,
) -> Result<PointCloud, InputError> {
    let mut cloud = PointCloud::default();
    let mut colors: Vec<[u8; 4]> = Vec::new();
    let mut lidar = LidarAttributes::default();
    let mut vindex: Option<Vec<u32>> = None;
    // (segment, index in viewpoints) of the last batch with a viewpoint.
    let mut last: Option<(u32, u32)> = None;
    let summary = super::stream_events(path, format, progress, &mut |ev| {
        match ev {
            // Colours and lidar attributes reserve as much at their first batch.
            Event::Reserve(n) => cloud.positions.reserve_exact(n as usize),
            Event::Batch { batch, segment } => {
                let n = batch.positions.len();
                let before = cloud.positions.len();
                match batch.viewpoint {
                    Some(v) => {
                        let vi = match last {
                            Some((s, i)) if s == segment => i,
                            _ => {
                                cloud.viewpoints.push(v);
                                let i =
                                    u32::try_from(cloud.viewpoints.len() - 1).unwrap_or(u32::MAX);
                                last = Some((segment, i));
                                i
                            }
                        };
                        vindex
                            .get_or_insert_with(|| vec![u32::MAX; before])
                            .extend(std::iter::repeat_n(vi, n));
                    }
                    None => {
                        if let Some(vi) = vindex.as_mut() {
                            vi.extend(std::iter::repeat_n(u32::MAX, n));
                        }
                    }
                }
                cloud.positions.extend_from_slice(&batch.positions);
                if let Some(c) = &batch.colors {
                    if colors.capacity() == 0 {
                        colors.reserve_exact(cloud.positions.capacity());
                    }
                    colors.extend_from_slice(c);
                }
                if let Some(l) = &batch.lidar {
                    if lidar.intensity.capacity() == 0 {
                        let cap = cloud.positions.capacity();
                        lidar.intensity.reserve_exact(cap);
                        lidar.classification.reserve_exact(cap);
                        lidar.return_number.reserve_exact(cap);
                    }
                    lidar.extend(l);
                }
            }
        }
        Ok(())
    })?;
    debug_assert!(!summary.has_color || colors.len() == cloud.positions.len());
    cloud.colors = summary.has_color.then_some(colors);
    cloud.lidar = summary.has_lidar.then_some(lidar);
    cloud.viewpoint_index = vindex;
    cloud.skipped_invalid = summary.skipped_invalid;
    cloud.crs = summary.crs;
    cloud.scanners = summary.scanners;
    cloud.sources = vec![path.to_path_buf()];
    Ok(cloud)
}

/// Largest header a reader looks at (PLY, PCD): a file whose header keyword
/// line is not within this many bytes is reported as having none.
const MAX_HEADER: u64 = 64 << 20;

/// The start of a file up to and including the first line whose first
/// whitespace-separated word is `keyword` (PLY `end_header`, PCD `DATA`), cut
/// at a line end; the whole file when it is shorter than that, or the first
/// [`MAX_HEADER`] bytes (cut at a line end) when the keyword is not there.
pub(crate) fn read_header(
    path: &Path,
    file_len: u64,
    keyword: &[u8],
) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| super::io_error(path, e))?;
    let mut head: Vec<u8> = Vec::new();
    let mut want = 64u64 << 10;
    let mut scanned = 0usize;
    loop {
        let target = want.min(file_len).min(MAX_HEADER);
        let missing = target.saturating_sub(head.len() as u64);
        (&mut f)
            .take(missing)
            .read_to_end(&mut head)
            .map_err(|e| super::io_error(path, e))?;
        let whole = (head.len() as u64) < target || head.len() as u64 >= file_len;
        // Look for the keyword line among the complete lines read so far.
        let complete = if whole {
            head.len()
        } else {
            memchr::memrchr(b'\n', &head).map_or(0, |p| p + 1)
        };
        let found = super::text_util::lines(&head[scanned.min(complete)..complete]).find_map(
            |(off, line)| {
                let word = line
                    .split(|b| b.is_ascii_whitespace())
                    .find(|w| !w.is_empty());
                (word == Some(keyword)).then_some(scanned + off + line.len())
            },
        );
        if let Some(end) = found {
            let end = memchr::memchr(b'\n', &head[end..]).map_or(head.len(), |p| end + p + 1);
            head.truncate(end);
            return Ok(head);
        }
        scanned = complete;
        if whole || target >= MAX_HEADER {
            head.truncate(complete);
            return Ok(head);
        }
        want *= 2;
    }
}
