"""The installed Python package: imported from PREFIX (PYTHONPATH=<prefix>/<site>), it loads the
prefix's facet libraries (its RPATH, not the build tree's) and integrates a view.
usage: python3 python_import.py PREFIX"""
import sys

import numpy as np

import facet

prefix = sys.argv[1]
tracker = facet.Tracker({"registration": {"enabled": False}}, camera=facet.Camera(64, 48, 60, 60, 31.5, 23.5))
T = np.diag([1.0, -1.0, -1.0, 1.0])
T[2, 3] = 0.8
tracker.integrate(depth=np.full((48, 64), 0.8, np.float32), T_world_cam=T)
libraries = {line.split()[-1] for line in open("/proc/self/maps") if "libfacet_" in line}
elsewhere = sorted(p for p in libraries if not p.startswith(prefix))
if not facet.__file__.startswith(prefix) or not libraries or elsewhere:
    sys.exit(f"python: facet from {facet.__file__}, libraries from outside the prefix: {elsewhere}")
print(f"python: {facet.__file__} with {len(libraries)} facet libraries of the prefix: {len(tracker.world)} faces")
