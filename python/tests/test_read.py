"""octasplat.open: header facts, the node table, read() against `octabake export`,
iter_nodes, the zero-copy raw view, verify; pandas interop."""

from __future__ import annotations

import gc
import json

import numpy as np
import pytest

import octasplat
from conftest import require, read_ply, run_cli


def cli_info(path) -> dict:
    r = run_cli("info", str(path), "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_header_facts_are_octabake_info(baked_bunny):
    info = cli_info(baked_bunny)
    with octasplat.open(baked_bunny) as f:
        assert f.levels == info["level_count"] >= 2
        assert f.node_count == sum(l["nodes"] for l in info["levels"])
        assert f.splat_count == sum(l["splats"] for l in info["levels"])
        assert list(f.origin) == info["origin"]
        for a in range(3):
            assert f.bounds[0][a] == pytest.approx(info["bounds_world"]["min"][a], rel=0, abs=1e-12)
            assert f.bounds[1][a] == pytest.approx(info["bounds_world"]["max"][a], rel=0, abs=1e-12)
        assert f.up == info["up_axis"]
        assert f.attributes == {"rgba8": (np.dtype(np.uint8), 4)}
        assert f.metadata["tool"] == "octabake" and f.metadata["sources"] == ["bunny_rgb.ply"]
        assert f.crs == []
        t = f.nodes
        assert t.dtype == octasplat.NODE_DTYPE and len(t) == f.node_count
        assert int(t["splat_count"].sum()) == f.splat_count
        assert t["level"][0] == f.levels - 1  # the root first
        assert (t["bounds_min"] <= t["bounds_max"]).all()
        # Node bounds are in world coordinates, inside the file's.
        assert (t["bounds_min"] >= np.array(f.bounds[0]) - 1e-6).all()


def test_level_0_round_trips_against_octabake_export(baked_bunny, tmp_path):
    for level in [0, 1]:
        ply = tmp_path / f"e{level}.ply"
        r = run_cli("export", str(baked_bunny), "--ply", str(ply), "--level", str(level))
        assert r.returncode == 0, r.stderr
        e = read_ply(ply)
        with octasplat.open(baked_bunny) as f:
            d = f.read(level=level)
        n = len(e)
        assert n > 1000
        assert d["centers"].shape == (n, 3) and d["centers"].dtype == np.float64
        assert d["normals"].shape == (n, 3) and d["normals"].dtype == np.float32
        assert d["vertices"].shape == (n, 9, 3) and d["vertex_normals"].shape == (n, 9, 3)
        # The export writes float coordinates for a file whose origin is zero, double
        # otherwise: equal to the format's precision means equal to what it writes.
        ct = e["x"].dtype
        assert np.array_equal(d["centers"][:, 0].astype(ct), e["x"])
        assert np.array_equal(d["centers"][:, 1].astype(ct), e["y"])
        assert np.array_equal(d["centers"][:, 2].astype(ct), e["z"])
        assert np.array_equal(d["normals"], np.stack([e["nx"], e["ny"], e["nz"]], axis=1))
        rgba = np.stack([e["red"], e["green"], e["blue"], e["alpha"]], axis=1)
        assert np.array_equal(d["rgba8"], rgba)
        # Vertex 0 is the centre, and its normal the splat's.
        assert np.array_equal(d["vertices"][:, 0], d["centers"])
        assert np.array_equal(d["vertex_normals"][:, 0], d["normals"])


def test_the_mesh_export_is_the_vertices(baked_bunny, tmp_path):
    ply = tmp_path / "m.ply"
    r = run_cli("export", str(baked_bunny), "--ply", str(ply), "--mesh")
    assert r.returncode == 0, r.stderr
    e = read_ply(ply)
    with octasplat.open(baked_bunny) as f:
        d = f.read(level=0)
    v = d["vertices"].reshape(-1, 3)
    ct = e["x"].dtype
    assert np.array_equal(v.astype(ct), np.stack([e["x"], e["y"], e["z"]], axis=1))
    assert np.array_equal(d["vertex_normals"].reshape(-1, 3), np.stack([e["nx"], e["ny"], e["nz"]], axis=1))


def test_iter_nodes_streams_what_read_returns(baked_bunny):
    with octasplat.open(baked_bunny) as f:
        whole = f.read(level=0, vertices=False)
        parts = list(f.iter_nodes(level=0, vertices=False))
        assert [i for i, _ in parts] == f.level_nodes(0)
        assert all(int(f.nodes["level"][i]) == 0 for i, _ in parts)
        for k in ["centers", "normals", "rgba8"]:
            assert np.array_equal(np.concatenate([a[k] for _, a in parts]), whole[k])
        assert "vertices" not in whole
        every = list(f.iter_nodes())
        assert len(every) == f.node_count
        assert sum(len(a["centers"]) for _, a in every) == f.splat_count


def rss_bytes() -> int:
    with open("/proc/self/statm") as s:
        return int(s.read().split()[1]) * 4096


def test_raw_is_a_zero_copy_view_of_the_mapping(baked_bunny):
    data = baked_bunny.read_bytes()
    f = octasplat.open(baked_bunny)
    views = [f.raw(i) for i in range(f.node_count)]
    a = views[1]
    n = int(f.nodes["splat_count"][1])
    off = int(f.nodes["data_offset"][1])
    assert a.shape == (n, 56) and a.dtype == np.uint8
    assert type(a.base).__name__ == "Mapping"  # the mapping itself, not a copy
    assert not a.flags.writeable and not a.flags.owndata
    assert a.tobytes() == data[off:off + 56 * n]
    with pytest.raises(ValueError):
        a[0, 0] = 1
    # The views keep the mapping alive after the file object is gone.
    f.close()
    del f
    gc.collect()
    assert a.tobytes() == data[off:off + 56 * n]
    assert sum(v.nbytes for v in views) == 56 * sum(len(v) for v in views)


def rss_anon() -> int:
    with open("/proc/self/status") as s:
        return int(next(l for l in s if l.startswith("RssAnon:")).split()[1]) * 1024


def test_raw_views_take_no_memory_of_their_own(tmp_path):
    # Views over every record of a file: they are the mapped file's pages (shared
    # page cache), not copies, so anonymous memory grows by their headers only.
    rng = np.random.default_rng(9)
    pts = rng.normal(size=(200_000, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    out = tmp_path / "s.osplat"
    octasplat.bake(pts, out=out, progress=False, node_splats=65536)
    gc.collect()
    before = rss_anon()
    f = octasplat.open(out)
    views = [f.raw(i) for i in range(f.node_count)]
    total = sum(v.nbytes for v in views)
    assert total > 150_000 * 56
    touched = sum(int(v[:, 0].sum()) for v in views)  # every page read
    grew = rss_anon() - before
    assert grew < total / 4, (grew, total)
    assert touched > 0
    del views, f


def test_verify_passes_on_a_good_file(baked_bunny):
    with octasplat.open(baked_bunny) as f:
        assert f.verify() is None


def test_pandas_dataframe_needs_no_copy_beyond_numpy(baked_bunny):
    pd = require("pandas")
    with octasplat.open(baked_bunny) as f:
        d = f.read(level=0, vertices=False)
    cols = {"x": d["centers"][:, 0], "y": d["centers"][:, 1], "z": d["centers"][:, 2],
            "intensity_like": d["rgba8"][:, 0]}
    df = pd.DataFrame(cols, copy=False)
    assert len(df) == len(d["centers"])
    assert np.shares_memory(df["intensity_like"].to_numpy(), d["rgba8"])
    assert np.array_equal(df["x"].to_numpy(), d["centers"][:, 0])


def test_a_closed_file_says_so(baked_bunny):
    f = octasplat.open(baked_bunny)
    f.close()
    with pytest.raises(ValueError, match="closed"):
        f.read()


def test_a_node_out_of_range_is_an_index_error(baked_bunny):
    with octasplat.open(baked_bunny) as f:
        with pytest.raises(IndexError, match="nodes"):
            f.raw(f.node_count)
        with pytest.raises(IndexError):
            f.read(nodes=[-1])


def test_a_packed_file_reads_as_octabake_export_reads_it(baked_bunny, tmp_path):
    """`octabake pack`'s nodes decode in read() and raw() as in `octabake export`
    (the same decoder), attributes exact, within the packing bound of the raw file."""
    packed = tmp_path / "packed.osplat"
    r = run_cli("pack", str(baked_bunny), "-o", str(packed))
    assert r.returncode == 0, r.stderr
    ply = tmp_path / "packed.ply"
    r = run_cli("export", str(packed), "--ply", str(ply), "--level", "0")
    assert r.returncode == 0, r.stderr
    e = read_ply(ply)
    with octasplat.open(packed) as f, octasplat.open(baked_bunny) as raw:
        d = f.read(level=0)
        d0 = raw.read(level=0)
        assert len(e) == len(d["centers"]) == len(d0["centers"]) > 1000
        ct = e["x"].dtype
        for a, name in enumerate("xyz"):
            assert np.array_equal(d["centers"][:, a].astype(ct), e[name])
        assert np.array_equal(d["normals"], np.stack([e["nx"], e["ny"], e["nz"]], axis=1))
        # Attributes are packed exactly.
        assert np.array_equal(d["rgba8"], d0["rgba8"])
        # Centres moved by at most 1/16 of the node's geometric error (SPEC.md,
        # *Packed nodes*): far below a thousandth of the model's size.
        diag = np.linalg.norm(np.ptp(d0["centers"], axis=0))
        assert np.abs(d["centers"] - d0["centers"]).max() < 1e-3 * diag
        # raw() of a packed node: the decoded records, (n, 56), read-only.
        level0 = [i for i, n in enumerate(f.nodes) if n["level"] == 0]
        rec = f.raw(level0[0])
        assert rec.shape == (f.nodes[level0[0]]["splat_count"], 56)
        assert not rec.flags.writeable
        assert rec.shape == raw.raw(level0[0]).shape
