"""Shared fixtures: the octabake binary (built by `cargo build --release`), the bunny
scan as numpy arrays, PLY writing and reading with numpy alone."""

from __future__ import annotations

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BUNNY = REPO / "assets" / "bunny.ply"


def octabake() -> str:
    """The CLI the bindings are checked against: $OCTABAKE, else target/release/octabake.
    Missing is a failure (the tests compare against it), never a skip."""
    exe = os.environ.get("OCTABAKE") or str(REPO / "target" / "release" / "octabake")
    if not os.access(exe, os.X_OK):
        pytest.fail(f"{exe}: no octabake binary: run `cargo build --release -p octasplat-bake` or set OCTABAKE")
    return exe


def require(module: str):
    """An interop package the tests need: missing is a failure saying what to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        pytest.fail(f"{module} is not installed: pip install {module} (python/tests need it)")


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([octabake(), *args], capture_output=True, text=True, timeout=600)


def cli_error(*args: str) -> str:
    """The CLI's error message for a command that must fail (without `error: `)."""
    r = run_cli(*args)
    assert r.returncode != 0, f"octabake {args} succeeded"
    msg = r.stderr.strip()
    assert msg.startswith("error: "), msg
    return msg[len("error: "):]


def read_ply(path) -> dict:
    """A binary little-endian PLY (the bunny, `octabake export`'s output) with numpy."""
    data = pathlib.Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[1] == "format binary_little_endian 1.0", header[1]
    types = {"float": "<f4", "double": "<f8", "uchar": "u1", "uint": "<u4"}
    fields, count = [], None
    for line in header:
        parts = line.split()
        if parts[:2] == ["element", "vertex"]:
            count = int(parts[2])
        elif parts and parts[0] == "element":
            break
        elif parts and parts[0] == "property":
            fields.append((parts[2], types[parts[1]]))
    return np.frombuffer(data, dtype=np.dtype(fields), count=count, offset=end)


def write_ply(path, points: np.ndarray, colors: np.ndarray | None = None) -> None:
    """Points (float64) and optional uint8 RGB as a binary little-endian PLY."""
    fields = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    props = "property double x\nproperty double y\nproperty double z\n"
    if colors is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        props += "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    rec = np.zeros(len(points), dtype=fields)
    rec["x"], rec["y"], rec["z"] = points[:, 0], points[:, 1], points[:, 2]
    if colors is not None:
        rec["red"], rec["green"], rec["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
    head = f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n{props}end_header\n"
    pathlib.Path(path).write_bytes(head.encode("ascii") + rec.tobytes())


@pytest.fixture(scope="session")
def bunny_points() -> np.ndarray:
    v = read_ply(BUNNY)
    return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)


@pytest.fixture(scope="session")
def bunny_colors(bunny_points) -> np.ndarray:
    i = np.arange(len(bunny_points))
    return np.stack([i % 251, i // 251 % 256, i * 37 % 253], axis=1).astype(np.uint8)


@pytest.fixture(scope="session")
def baked_bunny(tmp_path_factory, bunny_points, bunny_colors):
    """The bunny with colours baked by the CLI (small nodes: several levels)."""
    d = tmp_path_factory.mktemp("bunny")
    ply = d / "bunny_rgb.ply"
    write_ply(ply, bunny_points, bunny_colors)
    out = d / "bunny.osplat"
    r = run_cli("bake", str(ply), "-o", str(out), "--node-splats", "2048", "--quiet")
    assert r.returncode == 0, r.stderr
    return out
