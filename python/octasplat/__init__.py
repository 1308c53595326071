"""octasplat: bake point scans into curved octagonal splats, read .osplat files as numpy
arrays, render them to an array.

The package wraps the Rust crates (``octasplat-bake``, ``octasplat-format``,
``octasplat-player``) through its native module ``octasplat._native``; it has no
logic of its own. Options, defaults and validation are those of ``octabake bake``
(the bake's one parameter model), and errors carry the tools' messages.

    >>> import numpy as np, octasplat
    >>> octasplat.bake(points, out="scan.osplat", colors=rgb)
    >>> with octasplat.open("scan.osplat") as f:
    ...     level0 = f.read(level=0)          # dict of numpy arrays, world coordinates
    ...     records = f.raw(0)                # zero-copy (n, 56) uint8 view of node 0
    >>> image = octasplat.render("scan.osplat", size=(640, 480))   # (480, 640, 4) uint8
"""

from __future__ import annotations

import os
import sys
import time

import numpy as _np

# Mesa's device-select layer probes a display before offscreen rendering; the
# player's binaries switch it off the same way (`quiet_headless_vulkan`).
os.environ.setdefault("NODEVICE_SELECT", "1")


class FormatError(OSError, ValueError):
    """A `.osplat` file that cannot be read: missing, not an `.osplat` file, or damaged.

    The message is ``octabake``'s for the same file (``octabake info/verify/export``):
    the file, what is wrong, and where (section, node, level, splats).
    """


class BakeError(OSError, ValueError):
    """A bake that failed on its input or output (the message is ``octabake bake``'s)."""


class RenderError(RuntimeError):
    """A render that failed (no GPU adapter, a level cut over the memory budget, ...)."""


from . import _native  # noqa: E402  (the exceptions above must exist first)

#: The bake's defaults, from the parameter model (``Recipe::default()`` in bake/src/params.rs).
DEFAULTS = dict(_native.recipe_defaults())

__all__ = [
    "bake",
    "bake_files",
    "open",
    "render",
    "File",
    "FormatError",
    "BakeError",
    "RenderError",
    "DEFAULTS",
    "NODE_DTYPE",
]


class _Progress:
    """A bake's progress: a tqdm bar when tqdm is installed, else a plain line on
    stderr every 15 s (what ``octabake`` prints when stderr is not a terminal)."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        self._bar = tqdm(total=1000, unit="‰", leave=False) if tqdm is not None else None
        self._last_line = time.monotonic()

    def __call__(self, stage: str, fraction, line: str) -> None:
        if self._bar is not None:
            if fraction is not None:
                self._bar.update(max(0, int(fraction * 1000) - self._bar.n))
            self._bar.set_description(stage, refresh=False)
            self._bar.set_postfix_str(line)
        elif time.monotonic() - self._last_line >= 15.0:
            self._last_line = time.monotonic()
            print(f"octasplat: {line}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _progress_of(progress):
    if progress is True:
        return _Progress()
    if progress is False or progress is None:
        return None
    if callable(progress):
        return progress
    raise ValueError("progress: expected True, False or a callable(stage, fraction, line)")


def _run(fn, progress, *args):
    p = _progress_of(progress)
    try:
        return fn(*args, p)
    finally:
        if isinstance(p, _Progress):
            p.close()


def _vec3(name, v):
    if v is None:
        return None
    a = _np.asarray(v, dtype=_np.float64)
    if a.shape != (3,) or not _np.all(_np.isfinite(a)):
        raise ValueError(f"{name}: expected 3 finite numbers, got {v!r}")
    return [float(x) for x in a]


def bake(
    points,
    *,
    out,
    normals=None,
    colors=None,
    intensity=None,
    classification=None,
    return_number=None,
    viewpoints=None,
    viewpoint=None,
    k=DEFAULTS["k"],
    orient=DEFAULTS["orient"],
    flat=DEFAULTS["flat"],
    axes=DEFAULTS["axes"],
    node_splats=DEFAULTS["node_splats"],
    memory=None,
    threads=None,
    name="points.ply",
    progress=True,
):
    """Bake points (numpy arrays) into an ``.osplat`` splat file, as ``octabake bake`` does.

    The points go through the same pipeline as a file's (plan, tiles, merge): baking
    arrays gives the bytes ``octabake bake`` gives for the same points written to a
    file named ``name`` with the same options. The output is written atomically: on
    any error, or Ctrl-C (``KeyboardInterrupt``), no file is left. The GIL is
    released while the bake runs.

    Arrays (any C- or F-ordered layout; a bad one raises ``ValueError`` naming it):
      points          (N, 3) float64 or float32, world coordinates, all finite.
      normals         (N, 3) float, checked but not used: the bake estimates its own
                      normals, as ``octabake bake`` ignores a PLY's nx ny nz.
      colors          (N, 3) or (N, 4) uint8: the file's rgba8 attribute.
      intensity       (N,) uint16    \\
      classification  (N,) uint8      > lidar attributes: all three or none.
      return_number   (N,) uint8     /
      viewpoints      (N, 3) float: each point's scanner position (orient "auto"
                      then orients towards them).

    Options (``octabake bake --help``; defaults from the bake's parameter model):
      viewpoint       Viewpoint X,Y,Z (world coordinates) of the points without a
                      scanner position; with it every point has one, so auto orients
                      by viewpoint.
      k               Neighbours per point (10..=64).
      orient          Normal orientation: "auto" (viewpoint when every point has a
                      scanner position, else mst), "mst", "viewpoint", "none".
      flat            Flat splats (no polynomial lift, one normal per splat).
      axes            Splat axes: "covariance" (the paper) or "curvature".
      node_splats     Most splats per node of the level-of-detail hierarchy
                      (256..=1048576).
      memory          Memory the bake may use ("8G", "512M" or bytes; default: a
                      quarter of the RAM). It sets the tile size.
      threads         Worker threads (default: all cores). The output does not
                      depend on it.
      name            The source name the file's metadata records (as the CLI records
                      the input's file name); its extension sets the up axis as for
                      files (.las, .laz, .e57: +z; otherwise unknown).
      progress        True: a tqdm bar (a plain line every 15 s without tqdm);
                      False: none; or a callable(stage, fraction, line).

    Returns the bake's summary (the dict ``octabake bake --json`` prints).
    """
    if normals is not None:
        n = _np.asarray(normals)
        p = _np.asarray(points)
        if n.ndim != 2 or n.shape[1:] != (3,) or n.shape[0] != p.shape[0]:
            raise ValueError(f"normals: expected shape ({p.shape[0]}, 3), got {n.shape}")
    return _run(
        _native.bake_arrays,
        progress,
        points,
        os.fspath(out),
        str(name),
        colors,
        intensity,
        classification,
        return_number,
        viewpoints,
        _vec3("viewpoint", viewpoint),
        k,
        orient,
        flat,
        axes,
        node_splats,
        memory,
        threads,
    )


def bake_files(
    inputs,
    *,
    out,
    format=None,
    viewpoint=None,
    k=DEFAULTS["k"],
    orient=DEFAULTS["orient"],
    flat=DEFAULTS["flat"],
    axes=DEFAULTS["axes"],
    node_splats=DEFAULTS["node_splats"],
    memory=None,
    threads=None,
    work=None,
    progress=True,
):
    """Bake scan files (merged into one cloud) into an ``.osplat`` file: ``octabake bake``.

      inputs   Input files (.ply .xyz .pts .txt .las .laz .e57 .pcd).
      out      Output .osplat file (written atomically).
      format   Input format ("ply", "xyz", "las", "e57", "pcd"; default: from each
               file's extension).
      work     Keep the tiles in this directory (default: ``.OUT.work`` beside the
               output, removed at the end; a killed bake resumes from a kept one).

    The other options are :func:`bake`'s. Returns the bake's summary (``--json``).
    """
    if isinstance(inputs, (str, bytes, os.PathLike)):
        inputs = [inputs]
    return _run(
        _native.bake_files,
        progress,
        [os.fspath(p) for p in inputs],
        os.fspath(out),
        format,
        _vec3("viewpoint", viewpoint),
        k,
        orient,
        flat,
        axes,
        node_splats,
        memory,
        threads,
        None if work is None else os.fspath(work),
    )


#: The node table's structured dtype (:attr:`File.nodes`): bounds in world coordinates.
NODE_DTYPE = _np.dtype(
    [
        ("level", _np.uint8),
        ("splat_count", _np.uint32),
        ("first_splat", _np.uint64),
        ("first_child", _np.uint32),
        ("child_count", _np.uint16),
        ("geometric_error", _np.float32),
        ("bounds_min", _np.float64, (3,)),
        ("bounds_max", _np.float64, (3,)),
        ("data_offset", _np.uint64),
        ("checksum", _np.uint64),
    ]
)

_ATTR_DTYPES = {
    "u8": "<u1",
    "i8": "<i1",
    "u16": "<u2",
    "i16": "<i2",
    "u32": "<u4",
    "i32": "<i4",
    "f32": "<f4",
}


class File:
    """An opened ``.osplat`` file (:func:`open`): mapped, validated, its sections checked.

    Header facts: ``levels``, ``node_count``, ``splat_count``, ``bounds`` (world),
    ``origin``, ``up``, ``crs``, ``attributes``, ``metadata``; the node table
    ``nodes`` (a numpy structured array, :data:`NODE_DTYPE`); data:
    :meth:`read`, :meth:`iter_nodes`, :meth:`raw`, :meth:`verify`.
    """

    def __init__(self, path) -> None:
        self._map = _native.Mapping(os.fspath(path))
        h = self._map.header()
        self.path = os.fspath(path)
        self.version = tuple(h["version"])
        self.levels = int(h["levels"])
        self.node_count = int(h["node_count"])
        self.splat_count = int(h["splat_count"])
        self.origin = tuple(h["origin"])
        lo, hi = h["bounds_local"]
        self.bounds = (
            tuple(o + float(v) for o, v in zip(self.origin, lo)),
            tuple(o + float(v) for o, v in zip(self.origin, hi)),
        )
        self.up = h["up"]
        self.up_vector = None if h["up_vector"] is None else tuple(h["up_vector"])
        #: ``{name: (dtype, count)}`` of the per-splat attributes.
        self.attributes = {n: (_np.dtype(_ATTR_DTYPES[t]), int(c)) for n, t, c in h["attributes"]}
        import json

        self.metadata_text = h["metadata"]
        try:
            self.metadata = json.loads(self.metadata_text) if self.metadata_text else {}
        except ValueError:
            self.metadata = {}
        self.crs = list(self.metadata.get("crs", [])) if isinstance(self.metadata, dict) else []
        self._nodes = None

    # The context manager: the mapping is released when the last view of it goes.
    def __enter__(self) -> "File":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Drop this object's reference to the mapping (arrays from :meth:`raw` keep theirs)."""
        self._map = None

    def _m(self):
        if self._map is None:
            raise ValueError(f"{self.path}: the file is closed")
        return self._map

    @property
    def nodes(self):
        """The node table as a numpy structured array (:data:`NODE_DTYPE`), bounds in world coordinates."""
        if self._nodes is None:
            c = self._m().node_columns()
            t = _np.zeros(self.node_count, dtype=NODE_DTYPE)
            for name in NODE_DTYPE.names:
                if name in ("bounds_min", "bounds_max"):
                    t[name] = _np.asarray(self.origin) + c[name].astype(_np.float64)
                else:
                    t[name] = c[name]
            t.flags.writeable = False
            self._nodes = t
        return self._nodes

    def level_nodes(self, level: int = 0):
        """The nodes that show level ``level`` alone (0 the finest; above the root's: the root)."""
        if not 0 <= level <= 255:
            raise ValueError(f"level: expected 0..=255, got {level}")
        return list(self._m().level_cut(int(level)))

    def _columns(self, nodes, vertices):
        d = self._m().read([int(i) for i in nodes], bool(vertices))
        out = {k: v for k, v in d.items() if k != "attributes"}
        for name, (col, ty, count) in d["attributes"].items():
            a = col.view(_np.dtype(_ATTR_DTYPES[ty]))
            out[name] = a.reshape(-1) if count == 1 else a.reshape(-1, count)
        return out

    def read(self, level: int = 0, *, nodes=None, vertices: bool = True):
        """Level ``level``'s cut (or the given ``nodes``) as a dict of numpy arrays,
        in world coordinates: ``centers`` (N, 3) float64, ``normals`` (N, 3) float32,
        with ``vertices`` also ``vertices`` (N, 9, 3) float64 and ``vertex_normals``
        (N, 9, 3) float32 (the centre, then the octagon's ring), and one array per
        attribute (``rgba8`` (N, 4) uint8, ``intensity`` (N,) uint16, ...). Every
        node's checksum is checked before anything is returned
        (``FormatError`` naming the first bad node)."""
        if nodes is None:
            nodes = self.level_nodes(level)
        return self._columns(nodes, vertices)

    def iter_nodes(self, level=None, *, vertices: bool = True):
        """``(node, arrays)`` for each node of level ``level``'s cut (every node when
        ``None``), one node in memory at a time: for files larger than memory."""
        nodes = range(self.node_count) if level is None else self.level_nodes(level)
        for i in nodes:
            yield i, self._columns([i], vertices)

    def raw(self, node: int):
        """Node ``node``'s 56-byte splat records as a zero-copy, read-only (n, 56)
        uint8 view of the mapped file, checked first; its ``base`` is the mapping,
        which the array keeps alive. A packed node (``octabake pack``) stores no
        records: they are decoded, checked, into a new read-only array."""
        return self._m().raw(int(node))

    def verify(self) -> None:
        """Check every checksum and decode every splat (``octabake verify``);
        ``FormatError`` naming the first bad node."""
        self._m().verify()

    def __repr__(self) -> str:
        return (
            f"<octasplat.File {self.path!r}: {self.splat_count} splats in "
            f"{self.node_count} nodes over {self.levels} levels>"
        )


def open(path) -> File:  # noqa: A001 (the conventional name, as laspy.open)
    """Open an ``.osplat`` file: ``with octasplat.open(path) as f: ...``.

    The file is mapped and validated, its sections checked against their checksums;
    ``FormatError`` (an ``OSError`` and ``ValueError``) with ``octabake``'s message
    otherwise."""
    return File(path)


def render(
    path,
    *,
    eye=None,
    target=None,
    up=None,
    fov=None,
    size=(1024, 768),
    budget=None,
    level=None,
    color=None,
    background=None,
):
    """Render one frame of an ``.osplat`` file headless, as ``octaplay --png`` does
    (it works on a CPU adapter such as lavapipe): an (h, w, 4) uint8 RGBA array.

      eye, target, up  the camera in world coordinates (default: the whole model in view)
      fov              vertical field of view, degrees
      size             (width, height)
      budget           most splats drawn (default: the adapter's)
      level            draw this level's cut whole instead of the level of detail
      color            rgb, intensity, classification, elevation, normal or none
      background       (r, g, b) uint8
    """
    w, h = size
    return _native.render(
        os.fspath(path),
        _vec3("eye", eye),
        _vec3("target", target),
        _vec3("up", up),
        None if fov is None else float(fov),
        int(w),
        int(h),
        None if budget is None else int(budget),
        None if level is None else int(level),
        color,
        None if background is None else [int(c) for c in background],
    )
