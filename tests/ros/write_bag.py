#!/usr/bin/env python3
"""Writes a ROS 1 bag from a recorded sequence folder (frame-NNNNNN.depth.png + .pose.txt + intrinsics.txt),
as a robot's recording would hold it: depth images with camera info, and the camera's pose as tf.

The tf tree is world -> robot_base (/tf_static), robot_base -> flange (/tf) and flange -> camera_optical
(/tf_static). The flange's samples are NOT at the images' stamps: two per image, DELTA seconds before and
after it, placed symmetrically (rotation Exp(-w), Exp(+w) and translation -d, +d about the true pose), so
the pose at the image's stamp is only there by interpolation, and exactly there (tf2 interpolates
translation linearly and rotation by slerp). A second moving frame (a tool, not on the camera's chain)
is published at another rate.

usage: write_bag.py SEQUENCE OUT.bag [--encoding 16UC1|32FC1] [--depth-scale S] [--frames N]
                    [--drop-camera-tf] [--drop-last-flange] [--encoding-override ENC]
"""
import argparse
import struct
import sys
import zlib

import numpy as np
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from tf2_msgs.msg import TFMessage

T0 = 100.0  # the first image's stamp, seconds
PERIOD = 1.0  # between images
DELTA = 0.05  # the flange's samples on either side of an image


def read_png16(path):
    """A 16-bit greyscale, non-interlaced PNG (what the sequences hold) as a uint16 array."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG")
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 16 or colour != 0 or interlace != 0:
                sys.exit(f"{path}: expected a 16-bit greyscale non-interlaced PNG")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(height, 1 + 2 * width)
    if not raw[:, 0].any():  # every row unfiltered: the common case, read at once
        return raw[:, 1:].reshape(height, width, 2).astype(np.uint16) @ np.array([256, 1], dtype=np.uint16)
    rows = np.zeros((height, 2 * width), dtype=np.int32)
    prev = np.zeros(2 * width, dtype=np.int32)
    for v in range(height):
        f, line = raw[v, 0], raw[v, 1:].astype(np.int32)
        out = np.zeros(2 * width, dtype=np.int32)
        for i in range(2 * width):  # bpp = 2
            a = out[i - 2] if i >= 2 else 0
            b = prev[i]
            c = prev[i - 2] if i >= 2 else 0
            if f == 0:
                x = line[i]
            elif f == 1:
                x = line[i] + a
            elif f == 2:
                x = line[i] + b
            elif f == 3:
                x = line[i] + (a + b) // 2
            else:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                x = line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)
            out[i] = x & 0xFF
        rows[v], prev = out, out
    return (rows[:, 0::2] << 8 | rows[:, 1::2]).astype(np.uint16)


def rot(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def pose(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = R
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    q[3] = (m[k, j] - m[j, k]) / s
    return tuple(q)


def transform(parent, child, T, stamp):
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id, t.header.stamp = parent, child, rospy.Time.from_sec(stamp)
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = T[:3, 3]
    q = quaternion(T[:3, :3])
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
    return t


def organized_cloud(depth, K, scale, t):
    """The depth image back-projected (camera frame, metres, NaN where nothing was measured)."""
    h, w = depth.shape
    z = depth.astype(np.float64) * scale
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    xyz = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=-1).astype("<f4")
    xyz[depth == 0] = np.nan
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = rospy.Time.from_sec(t), "camera_optical"
    msg.height, msg.width, msg.is_bigendian, msg.is_dense = h, w, 0, False
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")]
    msg.point_step, msg.row_step = 12, 12 * w
    msg.data = xyz.tobytes()
    return msg


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--encoding", default="16UC1", choices=["16UC1", "32FC1", "cloud"],
                    help="cloud: organized sensor_msgs/PointCloud2 (x, y, z float32) on /camera/depth/points")
    ap.add_argument("--depth-scale", type=float, default=0.0001, help="metres per unit of the PNGs (for 32FC1)")
    ap.add_argument("--frames", type=int, default=0, help="only the first N frames")
    ap.add_argument("--drop-camera-tf", action="store_true", help="leave flange -> camera_optical out")
    ap.add_argument("--drop-last-flange", action="store_true", help="no flange sample after the last image")
    ap.add_argument("--encoding-override", help="write this encoding name on the images (an unknown one)")
    a = ap.parse_args()

    K = np.loadtxt(f"{a.sequence}/intrinsics.txt")
    frames = []
    k = 0
    while True:
        stem = f"{a.sequence}/frame-{k:06d}"
        try:
            frames.append((read_png16(stem + ".depth.png"), np.loadtxt(stem + ".pose.txt")))
        except FileNotFoundError:
            break
        k += 1
        if a.frames and k >= a.frames:
            break
    T_world_base = pose(rot([0, 0, 1], np.radians(10.0)), [0.10, -0.60, 0.05])
    X = pose(rot([1, 1, 0], np.radians(8.0)) @ rot([0, 0, 1], np.pi / 2), [0.07, 0.0, 0.045])  # flange -> camera
    w, d = np.array([0.01, -0.02, 0.015]), np.array([0.004, -0.003, 0.002])
    with rosbag.Bag(a.out, "w") as bag:
        static = [transform("world", "robot_base", T_world_base, T0)]
        if not a.drop_camera_tf:
            static.append(transform("flange", "camera_optical", X, T0))
        bag.write("/tf_static", TFMessage(transforms=static), rospy.Time.from_sec(T0 - 1.0))
        for k, (depth, T_world_cam) in enumerate(frames):
            t = T0 + k * PERIOD
            T_base_flange = np.linalg.inv(T_world_base) @ T_world_cam @ np.linalg.inv(X)
            R, p = T_base_flange[:3, :3], T_base_flange[:3, 3]
            angle = np.linalg.norm(w)
            samples = [(t - DELTA, pose(R @ rot(w, -angle), p - d)), (t + DELTA, pose(R @ rot(w, angle), p + d))]
            if a.drop_last_flange and k == len(frames) - 1:
                samples = samples[:1]
            for s, T in samples:
                bag.write("/tf", TFMessage(transforms=[transform("robot_base", "flange", T, s)]), rospy.Time.from_sec(s))
            # Another moving frame at another rate (three per image), off the camera's chain.
            for j in range(3):
                s = t + j * PERIOD / 3.0
                bag.write("/tf", TFMessage(transforms=[transform("world", "tool", pose(rot([0, 0, 1], s), [0, 0, 1]), s)]),
                          rospy.Time.from_sec(s))
            info = CameraInfo()
            info.header.stamp, info.header.frame_id = rospy.Time.from_sec(t), "camera_optical"
            info.height, info.width = depth.shape
            info.distortion_model, info.D = "plumb_bob", [0.0] * 5
            info.K = [float(x) for x in K.reshape(-1)]
            info.P = [K[0, 0], 0, K[0, 2], 0, 0, K[1, 1], K[1, 2], 0, 0, 0, 1, 0]
            if a.encoding == "cloud":
                bag.write("/camera/depth/camera_info", info, rospy.Time.from_sec(t))
                bag.write("/camera/depth/points", organized_cloud(depth, K, a.depth_scale, t), rospy.Time.from_sec(t))
                continue
            img = Image()
            img.header.stamp, img.header.frame_id = rospy.Time.from_sec(t), "camera_optical"
            img.height, img.width = depth.shape
            if a.encoding == "16UC1":
                img.encoding, img.step, img.data = "16UC1", 2 * depth.shape[1], depth.astype("<u2").tobytes()
            else:
                metres = depth.astype(np.float64) * a.depth_scale
                metres = metres.astype("<f4")
                img.encoding, img.step, img.data = "32FC1", 4 * depth.shape[1], metres.tobytes()
            if a.encoding_override:
                img.encoding = a.encoding_override
            img.is_bigendian = 0
            bag.write("/camera/depth/camera_info", info, rospy.Time.from_sec(t))
            bag.write("/camera/depth/image_rect_raw", img, rospy.Time.from_sec(t))
    print(f"wrote {a.out}: {len(frames)} images ({a.encoding}), tf at {2} samples per image + a tool frame")


if __name__ == "__main__":
    main()
