"""Benchmarks of the Python package (BENCHMARKS.md, "Python bindings").

    python python/bench/bench.py make N OUT.npy          # N points of a noisy torus
    python python/bench/bench.py bake-vs-cli IN.npy ROUNDS   # CPU s of octasplat.bake vs octabake bake
    python python/bench/bench.py read FILE.osplat        # level 0 into numpy, wall s

`bake-vs-cli` writes the points to a binary PLY once, then alternates, ROUNDS times,
`octabake bake that.ply` and a `python -c "octasplat.bake(np.load(...))"` of the same
points under `/usr/bin/time -f "%e %U %S %M"`, checks the two files are the same
bytes, and prints each run and the ratio of the medians of user + system seconds
(the Python run includes its interpreter start and `np.load`).
"""

from __future__ import annotations

import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve()
sys.path.insert(0, str(HERE.parents[1] / "tests"))
from conftest import octabake, write_ply  # noqa: E402


def make(n: int, out: str) -> None:
    rng = np.random.default_rng(1)
    u, v = rng.uniform(0, 2 * np.pi, (2, n))
    R, r = 10.0, 3.0
    p = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1)
    p += rng.normal(scale=0.01, size=p.shape)
    np.save(out, p)


def timed(cmd) -> tuple[float, float, float, int]:
    r = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M", *cmd], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{cmd} failed:\n{r.stderr}")
    e, u, s, m = r.stderr.strip().splitlines()[-1].split()
    return float(e), float(u), float(s), int(m)


def bake_vs_cli(npy: str, rounds: int) -> None:
    d = pathlib.Path(tempfile.mkdtemp(prefix="octasplat-bench-"))
    ply = d / "points.ply"
    write_ply(ply, np.load(npy))
    cli_out, py_out = d / "cli.osplat", d / "py.osplat"
    code = (
        "import numpy as np, octasplat; "
        f"octasplat.bake(np.load({npy!r}), out={str(py_out)!r}, name='points.ply', progress=False)"
    )
    cli, py = [], []
    for i in range(rounds):
        for who, cmd, out, acc in [
            ("cli", [octabake(), "bake", str(ply), "-o", str(cli_out), "--quiet"], cli_out, cli),
            ("python", [sys.executable, "-c", code], py_out, py),
        ]:
            out.unlink(missing_ok=True)
            t = timed(cmd)
            acc.append(t)
            print(f"round {i} {who:6}: {t[0]:.2f} s wall, {t[1] + t[2]:.2f} s CPU, {t[3] / 1024:.0f} MiB peak", flush=True)
        assert cli_out.read_bytes() == py_out.read_bytes(), "the two bakes differ"
    c = statistics.median(u + s for _, u, s, _ in cli)
    p = statistics.median(u + s for _, u, s, _ in py)
    print(f"median CPU: cli {c:.2f} s, python {p:.2f} s, ratio {p / c:.3f} (same bytes)")


def read(path: str) -> None:
    import octasplat

    with octasplat.open(path) as f:
        print(f"{path}: {f.splat_count} splats, {f.node_count} nodes, {f.levels} levels")
        for vertices in [False, True]:
            for _ in range(2):
                t0 = time.perf_counter()
                c0 = time.process_time()
                d = f.read(level=0, vertices=vertices)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                n = len(d["centers"])
                mb = sum(a.nbytes for a in d.values()) / 1e6
                print(f"read(level=0, vertices={vertices}): {n} splats, {mb:.0f} MB of arrays, "
                      f"{wall:.2f} s wall, {cpu:.2f} s CPU")
                del d


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "make":
        make(int(float(sys.argv[2])), sys.argv[3])
    elif cmd == "bake-vs-cli":
        bake_vs_cli(sys.argv[2], int(sys.argv[3]))
    elif cmd == "read":
        read(sys.argv[2])
    else:
        raise SystemExit(__doc__)
