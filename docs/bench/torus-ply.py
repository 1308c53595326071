#!/usr/bin/env python3
"""A torus (R = 1, r = 0.35), uniform by area (rejection on the ring), N points as a
binary little-endian PLY: python3 torus-ply.py N OUT.ply (seed 7; no numpy needed)."""
import math, random, struct, sys
n = int(sys.argv[1]); out = sys.argv[2]
random.seed(7)
R, r = 1.0, 0.35
buf = bytearray()
with open(out, 'wb') as f:
    f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n".encode())
    done = 0
    pk = struct.Struct('<fff').pack
    while done < n:
        u = random.random() * math.tau; v = random.random() * math.tau
        if random.random() * (R + r) > R + r * math.cos(v):
            continue
        c = R + r * math.cos(v)
        buf += pk(c * math.cos(u), c * math.sin(u), r * math.sin(v))
        done += 1
        if len(buf) > 1 << 22:
            f.write(buf); buf = bytearray()
    f.write(buf)
