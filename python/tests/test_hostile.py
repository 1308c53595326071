"""Hostile files: every malformed .osplat raises octasplat.FormatError (an OSError
and a ValueError) with the message `octabake verify` prints for the same file."""

from __future__ import annotations

import numpy as np
import pytest

import octasplat
from conftest import cli_error, run_cli

HEADER_BYTES = 256


def python_error(path) -> str:
    with pytest.raises(octasplat.FormatError) as e:
        with octasplat.open(path) as f:
            f.verify()
    assert isinstance(e.value, OSError) and isinstance(e.value, ValueError)
    return str(e.value)


def cases(good: bytes):
    """(name, bytes) of damaged copies of a good file: truncations, flipped bytes in
    the header, the tables, the node data and the end, a wrong magic, nothing."""
    n = len(good)
    yield "empty", b""
    yield "magic", b"GIF89a" + good[6:]
    for cut in [8, 100, HEADER_BYTES, HEADER_BYTES + 40, n // 3, n // 2, n - 1]:
        yield f"truncated at {cut}", good[:cut]
    rng = np.random.default_rng(12)
    offsets = sorted({9, 20, 64, 120, 200, HEADER_BYTES + 5, n // 5, n // 2, 2 * n // 3, n - 10,
                      *rng.integers(0, n, 12).tolist()})
    for at in offsets:
        b = bytearray(good)
        b[at] ^= 0x5A
        yield f"byte {at} flipped", bytes(b)
    yield "grown", good + b"\0" * 64


def test_every_damaged_file_raises_the_cli_message(baked_bunny, tmp_path):
    good = baked_bunny.read_bytes()
    checked = 0
    for name, data in cases(good):
        p = tmp_path / "bad.osplat"
        p.write_bytes(data)
        r = run_cli("verify", str(p))
        if r.returncode == 0:
            # A byte the format does not read (padding): both accept the file.
            with octasplat.open(p) as f:
                f.verify()
            continue
        want = r.stderr.strip().removeprefix("error: ")
        got = python_error(p)
        assert got == want, f"{name}:\n python: {got}\n cli:    {want}"
        checked += 1
    assert checked > 25, checked


def test_reading_a_damaged_node_raises_before_returning_data(baked_bunny, tmp_path):
    good = bytearray(baked_bunny.read_bytes())
    with octasplat.open(baked_bunny) as f:
        node = f.level_nodes(0)[1]
        off = int(f.nodes["data_offset"][node])
    good[off + 7] ^= 0x01
    p = tmp_path / "node.osplat"
    p.write_bytes(bytes(good))
    want = cli_error("export", str(p), "--ply", str(tmp_path / "x.ply"))
    with octasplat.open(p) as f:
        for call in [lambda: f.read(level=0), lambda: f.raw(node), lambda: list(f.iter_nodes(level=0))]:
            with pytest.raises(octasplat.FormatError) as e:
                call()
            # The same first line (the file, the node, its level and splats); the
            # export decodes every splat, read checks the checksum: the same cause here.
            assert str(e.value) == want
    assert not (tmp_path / "x.ply").exists()


def test_missing_files_and_directories(tmp_path):
    for p in [tmp_path / "nope.osplat", tmp_path]:
        want = cli_error("verify", str(p))
        assert python_error(p) == want
