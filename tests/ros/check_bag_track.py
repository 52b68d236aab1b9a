#!/usr/bin/env python3
"""facet track --bag against facet track on the folder the bag was written from (tests/ros/write_bag.py):
(a) depth as 16UC1 in the folder's own units, the poses only by tf interpolation: the same per-view result
    (the four sets, the deletions, the world's size; poses within 1e-6);
(b) depth as 32FC1 metres, and the same as an organized PointCloud2 (3 frames each): float depth is another input (z rounded to float before the
    back-projection moves a borderline pixel from one plane to another), so: every view integrated, no
    deletion on either side, the world's size within 10 %;
(c) a bag whose camera frame has no transform, one whose last image has no flange sample after it (tf
    would extrapolate), one read with a gap bound its samples miss (too old), and one with an unknown encoding: each refused with exit 1, naming the topic and
    the time stamp, before any view is integrated.
usage: check_bag_track.py FACET_BIN SEQUENCE CONFIG WORKDIR"""
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np

facet, sequence, config, work = sys.argv[1:5]
here = os.path.dirname(os.path.abspath(__file__))
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
failures = []


def run(args, expect_rc=0):
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != expect_rc:
        failures.append(f"{' '.join(args)}: exit {p.returncode}, expected {expect_rc}\n{p.stdout}\n{p.stderr}")
    return p.stdout + p.stderr


def bag(name, *options):
    path = os.path.join(work, name + ".bag")
    run([sys.executable, os.path.join(here, "write_bag.py"), sequence, path, *options])
    return path


def track(out, *source, frames=None):
    args = [facet, "track", *source, "--config", config, "--depth-scale", "0.0001", "--out", os.path.join(work, out)]
    if frames:
        args += ["--frames", frames]
    run(args)
    with open(os.path.join(work, out, "result.json")) as f:
        return json.load(f)["views"]


def compare(what, folder, from_bag, keys):
    if len(folder) != len(from_bag):
        failures.append(f"{what}: {len(folder)} views from the folder, {len(from_bag)} from the bag")
    for a, b in zip(folder, from_bag):
        for k in keys:
            if a[k] != b[k]:
                failures.append(f"{what}: {a['label']}: '{k}' differs: folder {a[k]}, bag {b[k]}")
        for k in ("T_world_cam", "T_world_cam_integrated"):
            d = np.abs(np.array(a[k]) - np.array(b[k])).max()
            if d > 1e-6:
                failures.append(f"{what}: {a['label']}: {k} differs by {d:.3g}")
    print(f"{what}: {len(from_bag)} views compared")


keys = ["label", "added", "validated", "removed", "occluded", "deletions", "inserted", "merged", "world_faces_after",
        "current_faces"]
folder = track("folder", sequence)
compare("16UC1, tf interpolated", folder, track("bag16", "--bag", bag("apc16")), keys)
folder3 = track("folder3", sequence, frames="0:3")
bag32 = track("bag32", "--bag", bag("apc32", "--encoding", "32FC1", "--frames", "3"))
if len(bag32) != 3 or any(v["deletions"] for v in folder3 + bag32):
    failures.append(f"32FC1 metres: {len(bag32)} views, deletions {[v['deletions'] for v in bag32]}")
elif abs(bag32[-1]["world_faces_after"] - folder3[-1]["world_faces_after"]) > 0.1 * folder3[-1]["world_faces_after"]:
    failures.append(f"32FC1 metres: world {bag32[-1]['world_faces_after']} faces, the folder's "
                    f"{folder3[-1]['world_faces_after']}")
print(f"32FC1 metres: world {bag32[-1]['world_faces_after']} faces (folder {folder3[-1]['world_faces_after']})")

cloud3 = track("bagcloud", "--bag", bag("apccloud", "--encoding", "cloud", "--frames", "3"), "--cloud-topic",
               "/camera/depth/points")
if len(cloud3) != 3 or any(v["deletions"] for v in cloud3):
    failures.append(f"PointCloud2: {len(cloud3)} views, deletions {[v['deletions'] for v in cloud3]}")
elif abs(cloud3[-1]["world_faces_after"] - folder3[-1]["world_faces_after"]) > 0.1 * folder3[-1]["world_faces_after"]:
    failures.append(f"PointCloud2: world {cloud3[-1]['world_faces_after']} faces, the folder's "
                    f"{folder3[-1]['world_faces_after']}")
print(f"PointCloud2: world {cloud3[-1]['world_faces_after']} faces (folder {folder3[-1]['world_faces_after']})")

refusals = {
    "no_camera_tf": (["--drop-camera-tf", "--frames", "2"],
                     "/camera/depth/image_rect_raw at t = 100.000000 s.*no transform connects 'world' and "
                     "'camera_optical'"),
    "extrapolation": (["--drop-last-flange", "--frames", "2"],
                      "/camera/depth/image_rect_raw at t = 101.000000 s.*robot_base -> flange.*does not extrapolate"),
    "too_old": (["--frames", "2", "--tf-max-gap", "0.01"],
                "/camera/depth/image_rect_raw at t = 100.000000 s.*robot_base -> flange is too old.*0.050 s away"),
    "encoding": (["--encoding-override", "rgb8", "--frames", "2"],
                 "/camera/depth/image_rect_raw at t = 100.000000 s.*encoding 'rgb8' is not a depth encoding"),
}
for name, (options, pattern) in refusals.items():
    out_dir = os.path.join(work, "refused_" + name)
    track_options = options[options.index("--tf-max-gap"):] if "--tf-max-gap" in options else []
    bag_options = [o for o in options if o not in track_options]
    text = run([facet, "track", "--bag", bag(name, *bag_options), *track_options, "--out", out_dir], expect_rc=1)
    if not re.search(pattern, text, re.S):
        failures.append(f"refusal {name}: expected /{pattern}/ in:\n{text}")
    if os.path.exists(os.path.join(out_dir, ".partial")) or os.path.exists(os.path.join(out_dir, "result.json")):
        failures.append(f"refusal {name}: a view was integrated before the refusal")
    print(f"refusal {name}: {text.strip().splitlines()[-1] if text.strip() else '(nothing)'}")

for f in failures:
    print("FAIL:", f)
print(f"checks: {'all passed' if not failures else f'{len(failures)} failed'}")
sys.exit(1 if failures else 0)
