"""octasplat.bake / bake_files against `octabake bake`: the same bytes for the same
points and options, the same defaults, the same option checks; bad arrays, Ctrl-C."""

from __future__ import annotations

import inspect
import os
import re
import signal
import threading
import time

import numpy as np
import pytest

import octasplat
from conftest import require, cli_error, run_cli, write_ply


def cli_bake(tmp_path, ply, *opts):
    out = tmp_path / "cli.osplat"
    r = run_cli("bake", str(ply), "-o", str(out), "--quiet", *opts)
    assert r.returncode == 0, r.stderr
    return out.read_bytes()


def test_arrays_bake_to_the_bytes_of_the_cli_on_the_bunny(tmp_path, bunny_points, bunny_colors):
    ply = tmp_path / "bunny_rgb.ply"
    write_ply(ply, bunny_points, bunny_colors)
    want = cli_bake(tmp_path, ply, "--node-splats", "2048", "--k", "20")
    assert len(want) > 100_000
    # C order, float64.
    out = tmp_path / "py.osplat"
    s = octasplat.bake(
        bunny_points, out=out, colors=bunny_colors, name=ply.name, node_splats=2048, k=20, progress=False
    )
    assert out.read_bytes() == want
    assert s["splats_written"] > 30_000
    # Fortran order and float32 (the bunny's points are float32 values) give the same bytes.
    out2 = tmp_path / "py2.osplat"
    pts = np.asfortranarray(bunny_points.astype(np.float32))
    assert not pts.flags.c_contiguous
    octasplat.bake(
        pts, out=out2, colors=np.asfortranarray(bunny_colors), name=ply.name, node_splats=2048, k=20,
        progress=False,
    )
    assert out2.read_bytes() == want


def test_bake_files_is_the_cli(tmp_path, bunny_points):
    ply = tmp_path / "b.ply"
    write_ply(ply, bunny_points)
    want = cli_bake(tmp_path, ply, "--orient", "mst", "--flat")
    out = tmp_path / "f.osplat"
    octasplat.bake_files([ply], out=out, orient="mst", flat=True, progress=False)
    assert out.read_bytes() == want
    assert not (tmp_path / ".f.osplat.work").exists()


def test_a_lidar_file_read_with_laspy_bakes_to_the_bytes_of_the_cli(tmp_path):
    laspy = require("laspy")
    rng = np.random.default_rng(4)
    n = 20_000
    # A wavy terrain on a 1 mm grid (LAS stores integers times the scale).
    xy = rng.uniform(0, 40, size=(n, 2))
    z = np.sin(xy[:, 0] / 5) * 2 + np.cos(xy[:, 1] / 7)
    pts = np.round(np.column_stack([xy + [500_000, 4_000_000], z + 100]) * 1000) / 1000
    header = laspy.LasHeader(point_format=1, version="1.2")
    header.scales = [0.001, 0.001, 0.001]
    header.offsets = [500_000, 4_000_000, 0]
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    las.intensity = rng.integers(0, 65535, n, dtype=np.uint16)
    las.classification = rng.integers(0, 19, n).astype(np.uint8)
    las.return_number = rng.integers(1, 4, n).astype(np.uint8)
    las.number_of_returns = np.full(n, 3, dtype=np.uint8)
    path = tmp_path / "tile.las"
    las.write(path)
    want = cli_bake(tmp_path, path, "--node-splats", "4096")

    back = laspy.read(path)
    points = np.column_stack([back.x, back.y, back.z])
    out = tmp_path / "py.osplat"
    octasplat.bake(
        points,
        out=out,
        intensity=np.asarray(back.intensity),
        classification=np.asarray(back.classification),
        return_number=np.asarray(back.return_number),
        name="tile.las",
        node_splats=4096,
        progress=False,
    )
    assert out.read_bytes() == want
    with octasplat.open(out) as f:
        assert f.up == "+z"
        assert set(f.attributes) == {"intensity", "classification", "return_number"}
        level0 = f.read(level=0, vertices=False)
        # Every splat carries one input point's attributes.
        assert set(np.unique(level0["classification"])) <= set(range(19))
        assert level0["intensity"].dtype == np.uint16
        assert 0.5 * n < len(level0["centers"]) <= n


def cli_defaults() -> dict:
    """`octabake bake --help`'s defaults."""
    text = run_cli("bake", "--help").stdout
    out = {}
    for flag in ["k", "orient", "axes", "node-splats"]:
        m = re.search(rf"--{flag} <[^>]+>\n(?:.*\n)*?.*\[default: ([^\]]+)\]", text)
        assert m, f"--{flag} has no default in octabake bake --help"
        out[flag.replace("-", "_")] = m.group(1)
    return out


def test_the_defaults_are_the_cli_defaults_from_the_one_parameter_model():
    cli = cli_defaults()
    sig = inspect.signature(octasplat.bake).parameters
    files = inspect.signature(octasplat.bake_files).parameters
    for name, value in cli.items():
        assert str(sig[name].default) == value, name
        assert str(files[name].default) == value, name
        assert str(octasplat.DEFAULTS[name]) == value, name
    assert sig["flat"].default is False and sig["memory"].default is None


def test_help_reads_like_the_cli_help():
    doc = octasplat.bake.__doc__
    cli = run_cli("bake", "--help").stdout
    for phrase in ["Neighbours per point (10..=64)", "Most splats per node of the level-of-detail hierarchy",
                   "Memory the bake may use", "The output does not\n"]:
        first = phrase.split("\n")[0]
        assert first in cli.replace("\n", " ") or first in cli, phrase
    for opt in ["k ", "orient ", "viewpoint ", "flat ", "axes ", "node_splats ", "memory ", "threads "]:
        assert f"\n      {opt}" in doc, opt
    assert "Neighbours per point (10..=64)." in doc


@pytest.mark.parametrize(
    "kwargs, arg, what",
    [
        (dict(points=np.zeros((10, 2))), "points", "shape (N, 3)"),
        (dict(points=np.zeros(30)), "points", "1 dimensions"),
        (dict(points=np.zeros((10, 3), dtype=np.int64)), "points", "int64"),
        (dict(points=np.array([[0.0, 0, 0], [np.nan, 0, 0]])), "points", "row 1 is not finite"),
        (dict(colors=np.zeros((9, 3), dtype=np.uint8)), "colors", "9 rows, but points has 10"),
        (dict(colors=np.zeros((10, 3), dtype=np.float32)), "colors", "uint8"),
        (dict(colors=np.zeros((10, 5), dtype=np.uint8)), "colors", "(N, 3) or (N, 4)"),
        (dict(normals=np.zeros((10, 2))), "normals", "shape (10, 3)"),
        (dict(intensity=np.zeros(10, np.uint16)), "intensity, classification, return_number", "all three"),
        (
            dict(intensity=np.zeros(10, np.int32), classification=np.zeros(10, np.uint8),
                 return_number=np.zeros(10, np.uint8)),
            "intensity", "uint16",
        ),
        (dict(viewpoints=np.zeros((3, 3))), "viewpoints", "3 rows, but points has 10"),
        (dict(viewpoint=[0, 1]), "viewpoint", "3 finite numbers"),
        (dict(orient="sideways"), "orient", "auto, mst, viewpoint or none"),
        (dict(memory="lots"), "memory", ""),
        (dict(progress=3), "progress", ""),
    ],
)
def test_bad_arrays_and_options_raise_value_error_naming_the_argument(tmp_path, kwargs, arg, what):
    args = dict(points=np.random.default_rng(1).normal(size=(10, 3)), out=tmp_path / "x.osplat", progress=False)
    args.update(kwargs)
    with pytest.raises(ValueError) as e:
        octasplat.bake(args.pop("points"), **args)
    msg = str(e.value)
    assert msg.startswith(f"{arg}:"), msg
    assert what in msg, msg
    assert not (tmp_path / "x.osplat").exists()


@pytest.mark.parametrize("flag, value", [("k", 5), ("node-splats", 100), ("threads", 0)])
def test_an_option_out_of_range_is_the_cli_message(tmp_path, bunny_points, flag, value):
    ply = tmp_path / "b.ply"
    write_ply(ply, bunny_points[:1000])
    want = cli_error("bake", str(ply), "-o", str(tmp_path / "c.osplat"), f"--{flag}", str(value))
    with pytest.raises(ValueError) as e:
        octasplat.bake(bunny_points[:1000], out=tmp_path / "p.osplat", **{flag.replace("-", "_"): value})
    if flag == "threads":
        # octabake checks --threads before the parameter model does (1 to 1024).
        assert "--threads" in str(e.value) and "--threads 0" in want
    else:
        # The CLI names the output it was baking, then this cause.
        assert want == f"baking {tmp_path / 'c.osplat'}\n  caused by: {e.value}"


def test_input_errors_are_the_cli_message(tmp_path):
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nend_header\n")
    want = cli_error("bake", str(bad), "-o", str(tmp_path / "o.osplat"))
    with pytest.raises(octasplat.BakeError) as e:
        octasplat.bake_files(bad, out=tmp_path / "o.osplat", progress=False)
    assert str(e.value) == want
    assert isinstance(e.value, OSError) and isinstance(e.value, ValueError)


def sphere(n, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3))
    return p / np.linalg.norm(p, axis=1, keepdims=True) * 10


def test_progress_reaches_the_callback(tmp_path):
    seen = []
    octasplat.bake(sphere(20_000), out=tmp_path / "s.osplat", progress=lambda *a: seen.append(a))
    stages = {s for s, _, _ in seen}
    assert {"plan", "tiles", "merge"} <= stages or {"tiles", "merge"} <= stages, stages
    fr = [f for _, f, _ in seen if f is not None]
    assert fr == sorted(fr) and all(0 <= f <= 1 for f in fr)


def test_the_gil_is_released_while_baking(tmp_path):
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    t = threading.Thread(target=tick)
    t0 = time.monotonic()
    t.start()
    # Large enough to take well over 0.5 s on an idle 2-core machine (60 000 points
    # took 0.33 s there).
    octasplat.bake(sphere(300_000), out=tmp_path / "g.osplat", progress=False)
    took = time.monotonic() - t0
    stop.set()
    t.join()
    # The other thread ran throughout (about every 10 ms), not only before and after.
    assert took > 0.5, took
    assert len(ticks) > 0.5 * took / 0.01, (len(ticks), took)


def test_ctrl_c_stops_the_bake_with_keyboard_interrupt_and_leaves_no_file(tmp_path):
    out = tmp_path / "big.osplat"
    pts = sphere(400_000)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        octasplat.bake(pts, out=out, memory="256M", progress=False)
    took = time.monotonic() - t0
    timer.cancel()
    assert not out.exists()
    assert os.listdir(tmp_path) == [], os.listdir(tmp_path)
    # It stopped at a check (before a tile or a merged node), not at the end.
    assert took < 60, took
