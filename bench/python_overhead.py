#!/usr/bin/env python3
"""What the Python path adds to a view: the APC shelf sequence (data/real/apc_shelf, 640 x 480 depth,
calib/tracker_sr300.json) through facet.Tracker, REPS passes of its 15 views, each pass a fresh tracker.
Per view it measures the Python call (time.perf_counter around tracker.integrate, from NumPy arrays
already in memory) and, inside the same call, the C++ path (Tracker.last_call_ms: the cloud made from the
depth buffer and SceneTracker::integrate, what `facet track` runs per view after reading its files).
Prints the medians of both and of their difference, and writes them as JSON with --json FILE.
usage: python_overhead.py [--reps N] [--json FILE]   (PYTHONPATH=<build>/python)"""
import argparse
import json
import pathlib
import statistics
import time

import numpy as np

import facet

root = pathlib.Path(__file__).resolve().parents[1]
ap = argparse.ArgumentParser()
ap.add_argument("--reps", type=int, default=5)
ap.add_argument("--json")
a = ap.parse_args()

seq = root / "data" / "real" / "apc_shelf"
frames = [(facet.load_depth_png(p), facet.load_pose(str(p).replace(".depth.png", ".pose.txt")))
          for p in sorted(seq.glob("frame-*.depth.png"))]
camera = facet.Camera.from_K(np.loadtxt(seq / "intrinsics.txt"), 640, 480)
python_ms, cpp_ms = [], []
for rep in range(a.reps):
    tracker = facet.Tracker(root / "calib" / "tracker_sr300.json", camera=camera)
    for k, (depth, T) in enumerate(frames):
        t0 = time.perf_counter()
        tracker.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=float(k))
        python_ms.append((time.perf_counter() - t0) * 1e3)
        cpp_ms.append(tracker.last_call_ms)
overhead = [p - c for p, c in zip(python_ms, cpp_ms)]
result = {"views": len(python_ms), "projector": tracker.projector,
          "median_python_ms": statistics.median(python_ms), "median_cpp_ms": statistics.median(cpp_ms),
          "median_overhead_ms": statistics.median(overhead), "max_overhead_ms": max(overhead)}
print(f"python_overhead: {result['views']} views ({a.reps} x {len(frames)}), {result['projector']}: median per view "
      f"Python {result['median_python_ms']:.2f} ms, C++ {result['median_cpp_ms']:.2f} ms, overhead "
      f"{result['median_overhead_ms'] * 1e3:.0f} us (max {result['max_overhead_ms'] * 1e3:.0f} us)")
if a.json:
    pathlib.Path(a.json).write_text(json.dumps(result, indent=1) + "\n")
