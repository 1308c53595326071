//! `octasplat._native`: the Python bindings of octasplat (PyO3 + rust-numpy), wrapped
//! by the pure-Python package in `python/octasplat/` (context manager, structured node
//! table, progress display). No logic of its own: the bake is `octasplat_bake`'s
//! `bake_cloud_to_file` / `bake_files` with the options of its parameter model
//! (`Recipe`, `RunOptions`), reading is `octasplat_format`'s `open_file`,
//! `decode_world`, `attribute_column`, `check_node` and `verify_node`, rendering is
//! `octasplat_player`'s `render_file`. Errors carry the tools' messages
//! (`octasplat_format::error_chain`).

// The zero-copy `raw` view hands numpy a pointer into the mapping
// (`PyArray::borrow_from_array`, unsafe by nature); nothing else here is unsafe.
#![allow(unsafe_code)]

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use octasplat_bake::io::{InputFormat, LidarAttributes, PointCloud};
use octasplat_bake::{
    Axes, BakeError, BakeOptions, MemoryBudget, Orient, ProgressReport, ProgressSink, Recipe,
    RunOptions,
};
use octasplat_format::{FileError, MappedSplatFile, VERTS_PER_SPLAT, WorldColumns, error_chain};
use pyo3::exceptions::{PyIndexError, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

/// `octasplat.<name>` (the exception classes live in the Python package, which
/// defines `FormatError(OSError, ValueError)` as `io.UnsupportedOperation` is defined).
fn exception(py: Python<'_>, name: &str, msg: String) -> PyErr {
    match py
        .import("octasplat")
        .and_then(|m| m.getattr(name))
        .and_then(|c| c.call1((msg.clone(),)))
    {
        Ok(e) => PyErr::from_value(e),
        Err(_) => PyRuntimeError::new_err(msg),
    }
}

fn file_error(py: Python<'_>, e: &FileError) -> PyErr {
    exception(py, "FormatError", error_chain(e))
}

/// A failed bake of `out`, worded as `octabake bake` reports it.
#[derive(Debug, thiserror::Error)]
#[error("baking {}", out.display())]
struct Baking {
    out: PathBuf,
    source: BakeError,
}

fn bake_error(py: Python<'_>, out: &Path, e: BakeError) -> PyErr {
    match e {
        BakeError::InvalidOption(m) => PyValueError::new_err(format!("invalid option: {m}")),
        BakeError::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
        source => exception(
            py,
            "BakeError",
            error_chain(&Baking {
                out: out.to_path_buf(),
                source,
            }),
        ),
    }
}

fn bad(arg: &str, what: String) -> PyErr {
    PyValueError::new_err(format!("{arg}: {what}"))
}

/// The numpy dtype name of an array-like, for messages.
fn dtype_of(a: &Bound<'_, PyAny>) -> String {
    a.getattr("dtype")
        .and_then(|d| d.str().map(|s| s.to_string()))
        .unwrap_or_else(|_| a.get_type().name().map_or("?".into(), |n| n.to_string()))
}

/// `points`-like: an `(n, 3)` float64 or float32 array (any strides), every value finite.
fn vec3s(arg: &str, a: &Bound<'_, PyAny>, n: Option<usize>) -> PyResult<Vec<[f64; 3]>> {
    fn rows<T: Copy + Into<f64>>(arg: &str, v: ArrayView2<'_, T>) -> PyResult<Vec<[f64; 3]>> {
        if v.ncols() != 3 {
            return Err(bad(
                arg,
                format!("expected shape (N, 3), got {:?}", v.shape()),
            ));
        }
        let mut out = Vec::with_capacity(v.nrows());
        for (i, r) in v.rows().into_iter().enumerate() {
            let p = [r[0].into(), r[1].into(), r[2].into()];
            if !p.iter().all(|c: &f64| c.is_finite()) {
                return Err(bad(arg, format!("row {i} is not finite: {p:?}")));
            }
            out.push(p);
        }
        Ok(out)
    }
    let v = if let Ok(x) = a.extract::<PyReadonlyArray2<'_, f64>>() {
        rows(arg, x.as_array())?
    } else if let Ok(x) = a.extract::<PyReadonlyArray2<'_, f32>>() {
        rows(arg, x.as_array())?
    } else {
        let ndim = a.getattr("ndim").and_then(|d| d.extract::<usize>()).ok();
        return Err(match ndim {
            Some(d) if d != 2 => bad(arg, format!("expected shape (N, 3), got {d} dimensions")),
            _ => bad(
                arg,
                format!(
                    "expected a float64 or float32 numpy array of shape (N, 3), got {}",
                    dtype_of(a)
                ),
            ),
        });
    };
    if let Some(n) = n
        && v.len() != n
    {
        return Err(bad(arg, format!("{} rows, but points has {n}", v.len())));
    }
    Ok(v)
}

/// A per-point column of `T` (`dtype` its numpy name), `n` long.
fn column<'py, T: numpy::Element + Copy>(
    arg: &str,
    dtype: &str,
    a: &Bound<'py, PyAny>,
    n: usize,
) -> PyResult<Vec<T>> {
    let x = a.extract::<PyReadonlyArray1<'py, T>>().map_err(|_| {
        bad(
            arg,
            format!(
                "expected a {dtype} numpy array of shape (N,), got {} (use .astype(numpy.{dtype}))",
                dtype_of(a)
            ),
        )
    })?;
    let v: ArrayView1<'_, T> = x.as_array();
    if v.len() != n {
        return Err(bad(
            arg,
            format!("{} values, but points has {n} rows", v.len()),
        ));
    }
    Ok(v.iter().copied().collect())
}

/// `colors`: `(n, 3)` or `(n, 4)` uint8.
fn colours(a: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<[u8; 4]>> {
    let x = a.extract::<PyReadonlyArray2<'_, u8>>().map_err(|_| {
        bad(
            "colors",
            format!(
                "expected a uint8 numpy array of shape (N, 3) or (N, 4), got {}",
                dtype_of(a)
            ),
        )
    })?;
    let v = x.as_array();
    if !(v.ncols() == 3 || v.ncols() == 4) {
        return Err(bad(
            "colors",
            format!("expected shape (N, 3) or (N, 4), got {:?}", v.shape()),
        ));
    }
    if v.nrows() != n {
        return Err(bad(
            "colors",
            format!("{} rows, but points has {n}", v.nrows()),
        ));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2], if r.len() == 4 { r[3] } else { 255 }])
        .collect())
}

/// The recipe's defaults, from `Recipe::default()` (the one parameter model): the
/// Python signature's defaults come from here.
#[pyfunction]
fn recipe_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let r = Recipe::default();
    let d = PyDict::new(py);
    d.set_item("k", r.k)?;
    d.set_item("orient", lower(r.orient))?;
    d.set_item("viewpoint", r.viewpoint)?;
    d.set_item("flat", r.flat)?;
    d.set_item("axes", lower(r.axes))?;
    d.set_item("node_splats", r.node_splats)?;
    d.set_item("memory_bytes", MemoryBudget::default().bytes())?;
    Ok(d)
}

fn lower(x: impl std::fmt::Debug) -> String {
    format!("{x:?}").to_lowercase()
}

fn parse_orient(s: &str) -> PyResult<Orient> {
    Ok(match s {
        "auto" => Orient::Auto,
        "mst" => Orient::Mst,
        "viewpoint" => Orient::Viewpoint,
        "none" => Orient::None,
        _ => {
            return Err(bad(
                "orient",
                format!("expected auto, mst, viewpoint or none, got {s:?}"),
            ));
        }
    })
}

fn parse_axes(s: &str) -> PyResult<Axes> {
    Ok(match s {
        "covariance" => Axes::Covariance,
        "curvature" => Axes::Curvature,
        _ => {
            return Err(bad(
                "axes",
                format!("expected covariance or curvature, got {s:?}"),
            ));
        }
    })
}

/// The bake's options from the keyword arguments, checked by the parameter model.
#[allow(clippy::too_many_arguments)]
fn options(
    k: usize,
    orient: &str,
    viewpoint: Option<[f64; 3]>,
    flat: bool,
    axes: &str,
    node_splats: u32,
    format: Option<&str>,
    memory: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    work: Option<PathBuf>,
) -> PyResult<BakeOptions> {
    let memory = match memory {
        None => MemoryBudget::default(),
        Some(m) => if let Ok(b) = m.extract::<u64>() {
            MemoryBudget::new(b)
        } else if let Ok(s) = m.extract::<String>() {
            MemoryBudget::parse(&s)
        } else {
            Err("expected a size such as \"8G\" or a number of bytes".into())
        }
        .map_err(|e| bad("memory", e))?,
    };
    let format = format
        .map(|f| f.parse::<InputFormat>())
        .transpose()
        .map_err(|e| bad("format", e.to_string()))?;
    let opts = BakeOptions {
        recipe: Recipe {
            k,
            orient: parse_orient(orient)?,
            viewpoint,
            flat,
            axes: parse_axes(axes)?,
            node_splats,
            format,
            ..Recipe::default()
        },
        run: RunOptions {
            threads,
            quiet: true,
            memory,
            work,
            ..RunOptions::default()
        },
    };
    opts.validate().map_err(|e| match e {
        BakeError::InvalidOption(m) => PyValueError::new_err(format!("invalid option: {m}")),
        e => PyValueError::new_err(e.to_string()),
    })?;
    Ok(opts)
}

/// Run `bake` on a thread of its own with the GIL released, while this thread
/// watches for signals (Ctrl-C: the bake is cancelled, its output removed, and
/// `KeyboardInterrupt` raised) and hands progress reports to `progress(stage,
/// fraction, line)`.
fn run_bake(
    py: Python<'_>,
    out: PathBuf,
    mut opts: BakeOptions,
    progress: Option<Bound<'_, PyAny>>,
    bake: impl FnOnce(&BakeOptions) -> Result<octasplat_bake::BakeSummary, BakeError> + Send + 'static,
) -> PyResult<Py<PyAny>> {
    // The reports not yet handed over: the latest of each stage, in order, so the
    // callback sees every stage however fast it passes, and at most one report a
    // stage per poll (every 100 ms) however often the bake reports.
    let latest: Arc<Mutex<Vec<ProgressReport>>> = Arc::default();
    if progress.is_some() {
        let l = Arc::clone(&latest);
        opts.run.report = Some(ProgressSink(Arc::new(move |r| {
            let mut pending = l.lock().unwrap_or_else(|e| e.into_inner());
            match pending.last_mut() {
                Some(last) if last.stage == r.stage => *last = r.clone(),
                _ => pending.push(r.clone()),
            }
        })));
    }
    let cancel = opts.run.cancel.clone();
    let (tx, rx) = mpsc::channel();
    // A `Receiver` is not `Sync`: the GIL-free waits borrow it through a mutex.
    let rx = Mutex::new(rx);
    let recv = |timeout: Option<Duration>| {
        let rx = rx.lock().unwrap_or_else(|e| e.into_inner());
        match timeout {
            Some(t) => rx.recv_timeout(t),
            None => rx.recv().map_err(|_| mpsc::RecvTimeoutError::Disconnected),
        }
    };
    std::thread::Builder::new()
        .name("octasplat-bake".into())
        .spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| bake(&opts)));
            let _ = tx.send(r);
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the bake thread: {e}")))?;
    let report = |py: Python<'_>| -> PyResult<()> {
        let pending = std::mem::take(&mut *latest.lock().unwrap_or_else(|e| e.into_inner()));
        if let Some(cb) = &progress {
            for r in pending {
                cb.call1((r.stage, r.fraction, r.line))?;
            }
        }
        let _ = py;
        Ok(())
    };
    let result = loop {
        match py.detach(|| recv(Some(Duration::from_millis(100)))) {
            Ok(r) => break r,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the bake thread ended without a result",
                ));
            }
        }
        if let Err(e) = py.check_signals().and_then(|()| report(py)) {
            cancel.cancel();
            // The bake stops at its next check and removes its temporary output.
            let _ = py.detach(|| recv(None));
            return Err(e);
        }
    };
    report(py)?;
    match result {
        Ok(Ok(summary)) => {
            let json = serde_json::to_string(&summary)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Ok(py.import("json")?.call_method1("loads", (json,))?.unbind())
        }
        Ok(Err(e)) => Err(bake_error(py, &out, e)),
        Err(panic) => {
            let m = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(PyRuntimeError::new_err(format!(
                "internal error in the bake (a bug): {m}"
            )))
        }
    }
}

/// Bake numpy arrays into an `.osplat` file (see `octasplat.bake`).
#[pyfunction]
#[pyo3(signature = (points, out, name, colors, intensity, classification, return_number,
    viewpoints, viewpoint, k, orient, flat, axes, node_splats, memory, threads, progress))]
#[allow(clippy::too_many_arguments)]
fn bake_arrays(
    py: Python<'_>,
    points: &Bound<'_, PyAny>,
    out: PathBuf,
    name: String,
    colors: Option<&Bound<'_, PyAny>>,
    intensity: Option<&Bound<'_, PyAny>>,
    classification: Option<&Bound<'_, PyAny>>,
    return_number: Option<&Bound<'_, PyAny>>,
    viewpoints: Option<&Bound<'_, PyAny>>,
    viewpoint: Option<[f64; 3]>,
    k: usize,
    orient: &str,
    flat: bool,
    axes: &str,
    node_splats: u32,
    memory: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let positions = vec3s("points", points, None)?;
    let n = positions.len();
    let colors = colors.map(|c| colours(c, n)).transpose()?;
    let lidar = match (intensity, classification, return_number) {
        (None, None, None) => None,
        (Some(i), Some(c), Some(r)) => Some(LidarAttributes {
            intensity: column::<u16>("intensity", "uint16", i, n)?,
            classification: column::<u8>("classification", "uint8", c, n)?,
            return_number: column::<u8>("return_number", "uint8", r, n)?,
        }),
        _ => {
            return Err(PyValueError::new_err(
                "intensity, classification, return_number: the file's lidar attributes go \
                 together: give all three or none",
            ));
        }
    };
    // Per-point scanner positions: a list of the distinct consecutive ones and an
    // index, as the readers deliver a file's scans.
    let (viewpoint_index, vps) = match viewpoints {
        None => (None, Vec::new()),
        Some(v) => {
            let per_point = vec3s("viewpoints", v, Some(n))?;
            let mut list: Vec<[f64; 3]> = Vec::new();
            let index = per_point
                .iter()
                .map(|p| {
                    if list.last() != Some(p) {
                        list.push(*p);
                    }
                    (list.len() - 1) as u32
                })
                .collect();
            (Some(index), list)
        }
    };
    let cloud = PointCloud {
        positions,
        colors,
        viewpoint_index,
        viewpoints: vps,
        sources: vec![PathBuf::from(name)],
        lidar,
        ..PointCloud::default()
    };
    let opts = options(
        k,
        orient,
        viewpoint,
        flat,
        axes,
        node_splats,
        None,
        memory,
        threads,
        None,
    )?;
    run_bake(py, out.clone(), opts, progress, move |o| {
        octasplat_bake::bake_cloud_to_file(&cloud, &out, o)
    })
}

/// Bake files into an `.osplat` file (see `octasplat.bake_files`).
#[pyfunction]
#[pyo3(signature = (inputs, out, format, viewpoint, k, orient, flat, axes, node_splats,
    memory, threads, work, progress))]
#[allow(clippy::too_many_arguments)]
fn bake_files(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out: PathBuf,
    format: Option<&str>,
    viewpoint: Option<[f64; 3]>,
    k: usize,
    orient: &str,
    flat: bool,
    axes: &str,
    node_splats: u32,
    memory: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    work: Option<PathBuf>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let opts = options(
        k,
        orient,
        viewpoint,
        flat,
        axes,
        node_splats,
        format,
        memory,
        threads,
        work,
    )?;
    run_bake(py, out.clone(), opts, progress, move |o| {
        octasplat_bake::bake_files(&inputs, &out, o)
    })
}

/// An opened `.osplat` file: the mapping and its validated layout.
#[pyclass(module = "octasplat._native", name = "Mapping", frozen)]
struct Mapping {
    file: Arc<MappedSplatFile>,
    path: PathBuf,
}

impl Mapping {
    fn node(&self, i: i64) -> PyResult<usize> {
        usize::try_from(i)
            .ok()
            .filter(|&i| i < self.file.node_count())
            .ok_or_else(|| {
                PyIndexError::new_err(format!(
                    "node {i}: the file has {} nodes",
                    self.file.node_count()
                ))
            })
    }

    /// `Err` when the file shrank while it was read.
    fn intact(&self, py: Python<'_>) -> PyResult<()> {
        self.file
            .check_intact()
            .map_err(|e| file_error(py, &FileError::Shrunk(e)))
    }
}

#[pymethods]
impl Mapping {
    /// Map and validate `path` (`octasplat.FormatError` with the tools' message otherwise).
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let file = py
            .detach(|| octasplat_format::open_file(&path))
            .map_err(|e| file_error(py, &e))?;
        Ok(Self {
            file: Arc::new(file),
            path,
        })
    }

    /// The file's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The header's facts: version, counts, origin, local bounds, up axis, attributes.
    fn header<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = self.file.file();
        let d = PyDict::new(py);
        d.set_item("version", f.version())?;
        d.set_item("levels", f.level_count())?;
        d.set_item("node_count", f.node_count())?;
        d.set_item("splat_count", f.splat_count())?;
        d.set_item("max_node_splats", f.max_node_splats())?;
        d.set_item("origin", f.origin())?;
        d.set_item("bounds_local", f.bounds())?;
        d.set_item("up", f.up_axis().name())?;
        d.set_item("up_vector", f.up_axis().vector())?;
        d.set_item("file_len", f.file_len())?;
        let attrs = PyList::empty(py);
        for a in f.attributes() {
            attrs.append((a.name.as_str(), a.ty.name(), a.count))?;
        }
        d.set_item("attributes", attrs)?;
        d.set_item("metadata", f.metadata())?;
        Ok(d)
    }

    /// The node table as columns (local bounds; the package adds the origin).
    fn node_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let nodes = self.file.nodes();
        let d = PyDict::new(py);
        // One column per scalar field of the node record, named as the field.
        macro_rules! columns {
            ($($field:ident),*) => { $(
                d.set_item(
                    stringify!($field),
                    PyArray1::from_iter(py, nodes.iter().map(|n| n.$field)),
                )?;
            )* };
        }
        columns!(
            level,
            splat_count,
            first_splat,
            first_child,
            child_count,
            geometric_error,
            data_offset,
            checksum
        );
        let b = |g: fn(&octasplat_format::NodeRecord) -> [f32; 3]| {
            let v: Vec<Vec<f32>> = nodes.iter().map(|n| g(n).to_vec()).collect();
            PyArray2::from_vec2(py, &v)
        };
        d.set_item(
            "bounds_min",
            b(|n| n.bounds_min).map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
        )?;
        d.set_item(
            "bounds_max",
            b(|n| n.bounds_max).map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
        )?;
        Ok(d)
    }

    /// The nodes that show level `level` alone (`SplatFile::level_cut`).
    fn level_cut(&self, level: u8) -> Vec<usize> {
        self.file.file().level_cut(level)
    }

    /// Nodes `nodes` decoded into world-coordinate columns, every node checked
    /// (checksum and scales) before anything is returned; with `vertices`, the 9
    /// vertices and vertex normals of every octagon too. Attribute columns are raw
    /// bytes `(N, size)` with their type and count (the package views them).
    #[pyo3(signature = (nodes, vertices))]
    fn read<'py>(
        &self,
        py: Python<'py>,
        nodes: Vec<i64>,
        vertices: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let nodes: Vec<usize> = nodes
            .iter()
            .map(|&i| self.node(i))
            .collect::<PyResult<_>>()?;
        let counts: Vec<usize> = nodes.iter().map(|&i| self.file.node_splats(i)).collect();
        let n: usize = counts.iter().sum();
        let centers = PyArray2::<f64>::zeros(py, [n, 3], false);
        let normals = PyArray2::<f32>::zeros(py, [n, 3], false);
        let (verts, vnormals) = if vertices {
            (
                Some(PyArray3::<f64>::zeros(py, [n, VERTS_PER_SPLAT, 3], false)),
                Some(PyArray3::<f32>::zeros(py, [n, VERTS_PER_SPLAT, 3], false)),
            )
        } else {
            (None, None)
        };
        let attrs: Vec<octasplat_format::Attribute> = self.file.attributes().to_vec();
        let cols: Vec<Bound<'py, PyArray2<u8>>> = attrs
            .iter()
            .map(|a| PyArray2::<u8>::zeros(py, [n, a.size()], false))
            .collect();
        {
            let mut c = centers.readwrite();
            let mut nn = normals.readwrite();
            let mut v = verts.as_ref().map(|a| a.readwrite());
            let mut vn = vnormals.as_ref().map(|a| a.readwrite());
            let mut ac: Vec<_> = cols.iter().map(|a| a.readwrite()).collect();
            let err = |e| PyRuntimeError::new_err(format!("{e}"));
            let c: &mut [[f64; 3]] = as_chunks(c.as_slice_mut().map_err(err)?);
            let nn: &mut [[f32; 3]] = as_chunks(nn.as_slice_mut().map_err(err)?);
            let v: Option<&mut [[[f64; 3]; VERTS_PER_SPLAT]]> = match v.as_mut() {
                Some(v) => Some(as_chunks9(v.as_slice_mut().map_err(err)?)),
                None => None,
            };
            let vn: Option<&mut [[[f32; 3]; VERTS_PER_SPLAT]]> = match vn.as_mut() {
                Some(v) => Some(as_chunks9(v.as_slice_mut().map_err(err)?)),
                None => None,
            };
            let ac: Vec<&mut [u8]> = ac
                .iter_mut()
                .map(|a| a.as_slice_mut().map_err(err))
                .collect::<PyResult<_>>()?;
            let file = &self.file;
            let path = &self.path;
            let r = py.detach(move || {
                decode_nodes(file, path, &nodes, &counts, c, nn, v, vn, ac, &attrs)
            });
            r.map_err(|e| file_error(py, &e))?;
        }
        self.intact(py)?;
        let d = PyDict::new(py);
        d.set_item("centers", centers)?;
        d.set_item("normals", normals)?;
        if let (Some(v), Some(vn)) = (verts, vnormals) {
            d.set_item("vertices", v)?;
            d.set_item("vertex_normals", vn)?;
        }
        let a = PyDict::new(py);
        for (attr, col) in self.file.attributes().iter().zip(cols) {
            a.set_item(&attr.name, (col, attr.ty.name(), attr.count))?;
        }
        d.set_item("attributes", a)?;
        Ok(d)
    }

    /// Node `node`'s splat records, checked, as a zero-copy read-only `(n, 56)` uint8
    /// view of the mapping (its `base` is this object, which keeps the mapping alive).
    fn raw<'py>(slf: &Bound<'py, Self>, node: i64) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let py = slf.py();
        let me = slf.get();
        let i = me.node(node)?;
        me.file
            .check_node(i)
            .map_err(|e| file_error(py, &FileError::node(&me.path, &me.file.file(), i, e)))?;
        me.intact(py)?;
        if me.file.is_packed(i) {
            // A packed node has no 56-byte records in the file: they are decoded
            // (checked) into a new array, as the players decode them before upload.
            let d = me
                .file
                .checked_node(i)
                .map_err(|e| file_error(py, &FileError::node(&me.path, &me.file.file(), i, e)))?;
            let bytes = d.record_bytes();
            let rows = bytes.len() / octasplat_format::RECORD_BYTES;
            let owned = numpy::ndarray::Array2::from_shape_vec(
                (rows, octasplat_format::RECORD_BYTES),
                bytes.to_vec(),
            )
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let arr = PyArray2::from_owned_array(py, owned);
            arr.call_method1("setflags", (false,))?;
            return Ok(arr);
        }
        let bytes = me.file.node_record_bytes(i);
        let view = ArrayView2::from_shape(
            (
                bytes.len() / octasplat_format::RECORD_BYTES,
                octasplat_format::RECORD_BYTES,
            ),
            bytes,
        )
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        // SAFETY: `view` points into the mapping owned by `me.file`, an `Arc` held by
        // `slf`, which numpy keeps as the array's base: the memory lives as long as the
        // array. The mapping is read-only (PROT_READ): the array is made read-only
        // before it is returned, so numpy never writes through it.
        let arr = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        arr.call_method1("setflags", (false,))?;
        Ok(arr)
    }

    /// Every node decoded and checked in full (`octabake verify`): `None`, or
    /// `octasplat.FormatError` naming the first bad node.
    fn verify(&self, py: Python<'_>) -> PyResult<()> {
        let file = &self.file;
        let bad = py.detach(|| {
            let f = file.file();
            (0..f.node_count())
                .into_par_iter()
                .find_map_first(|i| f.verify_node(i).err().map(|e| (i, e)))
        });
        self.intact(py)?;
        if let Some((i, e)) = bad {
            return Err(file_error(
                py,
                &FileError::node(&self.path, &self.file.file(), i, e),
            ));
        }
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!("<octasplat mapping of {}>", self.path.display())
    }
}

fn as_chunks<T: Copy>(s: &mut [T]) -> &mut [[T; 3]] {
    let (chunks, rest) = s.as_chunks_mut::<3>();
    debug_assert!(rest.is_empty());
    chunks
}

fn as_chunks9<T: Copy>(s: &mut [T]) -> &mut [[[T; 3]; VERTS_PER_SPLAT]] {
    s.as_chunks_mut::<3>()
        .0
        .as_chunks_mut::<VERTS_PER_SPLAT>()
        .0
}

/// Decode `nodes` (of `counts` splats) into consecutive stretches of the columns,
/// nodes in parallel; the first bad node (in the order given) is the error.
#[allow(clippy::too_many_arguments)]
fn decode_nodes(
    file: &MappedSplatFile,
    path: &Path,
    nodes: &[usize],
    counts: &[usize],
    mut c: &mut [[f64; 3]],
    mut nn: &mut [[f32; 3]],
    mut v: Option<&mut [[[f64; 3]; VERTS_PER_SPLAT]]>,
    mut vn: Option<&mut [[[f32; 3]; VERTS_PER_SPLAT]]>,
    mut ac: Vec<&mut [u8]>,
    attrs: &[octasplat_format::Attribute],
) -> Result<(), FileError> {
    struct Job<'a> {
        node: usize,
        cols: WorldColumns<'a>,
        attrs: Vec<&'a mut [u8]>,
    }
    let mut jobs = Vec::with_capacity(nodes.len());
    for (&node, &k) in nodes.iter().zip(counts) {
        let (c0, c1) = std::mem::take(&mut c).split_at_mut(k);
        c = c1;
        let (n0, n1) = std::mem::take(&mut nn).split_at_mut(k);
        nn = n1;
        let v0 = v.take().map(|s| {
            let (a, b) = s.split_at_mut(k);
            v = Some(b);
            a
        });
        let vn0 = vn.take().map(|s| {
            let (a, b) = s.split_at_mut(k);
            vn = Some(b);
            a
        });
        let mut a0 = Vec::with_capacity(ac.len());
        for (col, a) in ac.iter_mut().zip(attrs) {
            let (x, y) = std::mem::take(col).split_at_mut(k * a.size());
            *col = y;
            a0.push(x);
        }
        jobs.push(Job {
            node,
            cols: WorldColumns {
                centers: c0,
                normals: n0,
                vertices: v0,
                vertex_normals: vn0,
            },
            attrs: a0,
        });
    }
    let f = file.file();
    let bad = jobs.into_par_iter().find_map_first(|j| {
        if let Err(e) = f.decode_world(j.node, j.cols) {
            return Some((j.node, e));
        }
        for (out, a) in j.attrs.into_iter().zip(attrs) {
            if let Err(e) = f.attribute_column(j.node, a, out) {
                return Some((j.node, e));
            }
        }
        None
    });
    match bad {
        Some((i, e)) => Err(FileError::node(path, &f, i, e)),
        None => Ok(()),
    }
}

/// Render one frame of `path` headless (`octaplay --png`'s path) into an
/// `(h, w, 4)` uint8 array.
#[pyfunction]
#[pyo3(signature = (path, eye, target, up, fov, width, height, budget, level, color, background))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    path: PathBuf,
    eye: Option<[f64; 3]>,
    target: Option<[f64; 3]>,
    up: Option<[f64; 3]>,
    fov: Option<f32>,
    width: u32,
    height: u32,
    budget: Option<u64>,
    level: Option<u8>,
    color: Option<&str>,
    background: Option<[u8; 3]>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    use octasplat_player::{ColorMode, LodOptions, RenderOptions, Style, camera::CameraSpec};
    if width == 0 || height == 0 {
        return Err(bad(
            "size",
            format!("{width}x{height}: both must be at least 1"),
        ));
    }
    let color = color
        .map(|c| {
            ColorMode::from_name(c).ok_or_else(|| {
                bad(
                    "color",
                    format!(
                        "wants rgb, intensity, classification, elevation, normal or none, got {c:?}"
                    ),
                )
            })
        })
        .transpose()?;
    let mut style = Style::default();
    if let Some(b) = background {
        style.background = b;
    }
    let opts = RenderOptions {
        width,
        height,
        camera: None,
        world_camera: CameraSpec {
            eye,
            target,
            up,
            fov_y_deg: fov,
            scanner: None,
        },
        style,
        lod: LodOptions {
            budget,
            level,
            color,
            ..LodOptions::default()
        },
    };
    let r = py.detach(|| octasplat_player::render_file(&path, &opts));
    let (image, _warnings) = r.map_err(|e| exception(py, "RenderError", error_chain(&e)))?;
    let (w, h) = (image.width as usize, image.height as usize);
    let a = PyArray1::from_vec(py, image.rgba);
    a.reshape([h, w, 4])
}

/// The native half of the `octasplat` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(recipe_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(bake_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(bake_files, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_class::<Mapping>()?;
    m.add("RECORD_BYTES", octasplat_format::RECORD_BYTES)?;
    Ok(())
}
