"""Open3D 0.20 reference for the octabake benchmark.

Reads N×3 little-endian f64 points from a raw file, runs
estimate_normals(KNN 16) + orient_normals_consistent_tangent_plane(16),
prints one JSON line with the timings and the peak RSS.
Usage: python3 open3d_normals.py POINTS.f64 [K]
"""
import json
import resource
import sys
import time

import numpy as np
import open3d as o3d

path = sys.argv[1]
k = int(sys.argv[2]) if len(sys.argv) > 2 else 16
pts = np.fromfile(path, dtype="<f8").reshape(-1, 3)
pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
t0 = time.perf_counter()
pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=k))
t1 = time.perf_counter()
pcd.orient_normals_consistent_tangent_plane(k)
t2 = time.perf_counter()
ru = resource.getrusage(resource.RUSAGE_SELF)
peak = ru.ru_maxrss * 1024
print(json.dumps({
    "points": len(pts),
    "k": k,
    "estimate_normals_s": t1 - t0,
    "orient_s": t2 - t1,
    "total_s": t2 - t0,
    "peak_bytes": peak,
    "cpu_s_process": ru.ru_utime + ru.ru_stime,
    "open3d": o3d.__version__,
}))
