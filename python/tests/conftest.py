"""Shared fixtures: the source tree, the facet tool and the APC shelf sequence (data/real/apc_shelf)."""
import os
import pathlib

import numpy as np
import pytest

import facet

ROOT = pathlib.Path(os.environ.get("FACET_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
APC = ROOT / "data" / "real" / "apc_shelf"
SR300_CONFIG = ROOT / "calib" / "tracker_sr300.json"


@pytest.fixture(scope="session")
def facet_bin():
    path = os.environ.get("FACET_BIN")
    if not path:
        pytest.skip("FACET_BIN (the facet tool) is not set: ctest sets it")
    return path


@pytest.fixture(scope="session")
def apc_frames():
    """The 15 views: (depth uint16 in 0.1 mm, T_world_cam) each, read once."""
    frames = []
    for k in range(100):
        stem = APC / f"frame-{k:06d}"
        if not (stem.parent / (stem.name + ".depth.png")).exists():
            break
        frames.append((facet.load_depth_png(f"{stem}.depth.png"), facet.load_pose(f"{stem}.pose.txt")))
    assert len(frames) == 15
    return frames


@pytest.fixture(scope="session")
def apc_camera():
    return facet.Camera.from_K(np.loadtxt(APC / "intrinsics.txt"), 640, 480)


def apc_tracker(camera):
    return facet.Tracker(SR300_CONFIG, camera=camera)
