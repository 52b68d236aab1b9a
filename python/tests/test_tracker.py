"""facet.Tracker on the APC shelf sequence: the same result as `facet track`, view by view; bad input
refused with a message and the world untouched; a failure mid-sequence changes nothing after it."""
import json
import subprocess
import threading

import numpy as np
import pytest

import facet
from conftest import APC, SR300_CONFIG, apc_tracker


def test_apc_sequence_equals_facet_track(tmp_path, facet_bin, apc_frames, apc_camera):
    out = tmp_path / "track"
    subprocess.run([facet_bin, "track", str(APC), "--config", str(SR300_CONFIG), "--depth-scale", "0.0001", "--out",
                    str(out)], check=True, capture_output=True)
    expected = json.loads((out / "result.json").read_text())["views"]
    tracker = apc_tracker(apc_camera)
    for k, ((depth, T), want) in enumerate(zip(apc_frames, expected)):
        r = tracker.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=float(k))
        got = {"added": r.added, "validated": r.validated, "removed": r.removed, "occluded": r.occluded,
               "deletions": [{"face": d["face"], "rule": d["rule"]} for d in r.deleted], "inserted": r.inserted,
               "merged": r.merged, "world_faces_after": r.world_faces, "current_faces": r.current_faces}
        for key, value in got.items():
            assert value == want[key], f"view {k}: {key}"
        assert np.allclose(r.T_world_cam_integrated, np.array(want["T_world_cam_integrated"]), atol=1e-12)
        assert r.registration["translation_mm"] == pytest.approx(want["registration"]["translation_mm"], abs=1e-9)
        assert set(r.timings_ms) >= {"reconstruct", "register", "project", "classify", "update", "total"}
        assert tracker.world.validate() == []
    assert json.loads(tracker.world.to_json()) == json.loads((out / "world.json").read_text())


def test_a_cloud_array_integrates_as_the_depth_does(apc_frames, apc_camera):
    depth, T = apc_frames[0]
    c = apc_camera
    z = depth.astype(np.float64) * 0.0001
    u, v = np.meshgrid(np.arange(c.width), np.arange(c.height))
    cloud = np.stack([(u - c.cx) * z / c.fx, (v - c.cy) * z / c.fy, z], axis=-1).astype(np.float32)
    cloud[depth == 0] = np.nan
    from_cloud, from_depth = apc_tracker(apc_camera), apc_tracker(apc_camera)
    rc = from_cloud.integrate(cloud=cloud, T_world_cam=T)
    rd = from_depth.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001)
    # The same measurement in float32 either way (the depth path rounds each point once, the cloud was
    # rounded by NumPy): the same view, to within a face.
    assert abs(rc.current_faces - rd.current_faces) <= 1 and abs(len(rc.added) - len(rd.added)) <= 1
    assert from_cloud.world.validate() == [] and abs(rc.coverage - rd.coverage) < 0.01


def test_bad_arrays_raise_and_leave_the_world_as_it_was(apc_frames, apc_camera):
    tracker = apc_tracker(apc_camera)
    depth, T = apc_frames[0]
    tracker.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001)
    before = tracker.world.to_json()
    nan_pose = T.copy()
    nan_pose[0, 3] = np.nan
    sheared = T.copy()
    sheared[0, 1] += 0.1
    cases = [
        (dict(depth=depth.astype(np.int32), T_world_cam=T), "dtype int32, expected uint16"),
        (dict(depth=depth.astype(np.float64), T_world_cam=T), "dtype float64"),
        (dict(depth=depth[:240], T_world_cam=T), "the array is 240 x 640, the camera needs 480 x 640"),
        (dict(depth=np.asfortranarray(depth), T_world_cam=T), "not C-contiguous"),
        (dict(depth=depth[:, ::-1], T_world_cam=T), "not C-contiguous"),
        (dict(depth=depth, T_world_cam=nan_pose), "T_world_cam: not finite"),
        (dict(depth=depth, T_world_cam=sheared), "not a rigid transform"),
        (dict(depth=depth, T_world_cam=np.eye(3)), "T_world_cam: expected a 4 x 4 array"),
        (dict(depth=depth, cloud=np.zeros((480, 640, 3), np.float32), T_world_cam=T), "exactly one of depth= and cloud="),
        (dict(T_world_cam=T), "exactly one of depth= and cloud="),
        (dict(cloud=np.zeros((480, 640, 3), np.float64), T_world_cam=T), "cloud: dtype float64, expected float32"),
        (dict(depth=depth, T_world_cam=T, depth_scale=0.0), "depth_scale: must be positive"),
        (dict(depth=depth, T_world_cam=T, intrinsics=facet.Camera(640, 480, 500, 500, 320, 240)),
         "not the tracker's camera"),
    ]
    for kwargs, message in cases:
        kwargs.setdefault("depth_scale", 0.0001)
        with pytest.raises(facet.Error, match=message) as e:
            tracker.integrate(**kwargs)
        assert e.value.code == "invalid-argument"
        assert tracker.world.to_json() == before and tracker.views == 1


def test_a_failure_mid_sequence_changes_nothing_after_it(apc_frames, apc_camera):
    straight, interrupted = apc_tracker(apc_camera), apc_tracker(apc_camera)
    for k, (depth, T) in enumerate(apc_frames[:5]):
        straight.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=float(k))
    for k, (depth, T) in enumerate(apc_frames[:5]):
        if k == 3:
            before = interrupted.world.to_json()
            bad = T.copy()
            bad[2, 3] = np.inf
            with pytest.raises(facet.Error):
                interrupted.integrate(depth=depth, T_world_cam=bad, depth_scale=0.0001, time_s=float(k))
            with pytest.raises(ZeroDivisionError):  # the caller's own exception between two views
                1 / 0
            assert interrupted.world.to_json() == before
        interrupted.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=float(k))
    assert interrupted.world.to_json() == straight.world.to_json()
    assert interrupted.state_json() == straight.state_json()


def test_state_survives_save_and_load(tmp_path, apc_frames, apc_camera):
    a = apc_tracker(apc_camera)
    for k, (depth, T) in enumerate(apc_frames[:4]):
        a.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=float(k))
    a.save(tmp_path / "state.json")
    b = apc_tracker(apc_camera)
    b.load(tmp_path / "state.json")
    depth, T = apc_frames[4]
    ra = a.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=4.0)
    rb = b.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001, time_s=4.0)
    assert (ra.added, ra.validated, ra.removed, ra.occluded) == (rb.added, rb.validated, rb.removed, rb.occluded)
    assert a.world.to_json() == b.world.to_json()
    with pytest.raises(facet.Error, match="state.json") as e:
        b.load(tmp_path / "missing" / "state.json")
    assert e.value.code == "invalid-file"


def test_the_gil_is_released_while_a_view_is_integrated(apc_frames, apc_camera):
    tracker = apc_tracker(apc_camera)
    depth, T = apc_frames[0]
    ticks, done = [0], threading.Event()

    def view():
        tracker.integrate(depth=depth, T_world_cam=T, depth_scale=0.0001)
        done.set()

    worker = threading.Thread(target=view)
    worker.start()
    while not done.is_set():
        ticks[0] += 1
    worker.join()
    # The integrate takes tens of milliseconds; with the GIL held, this loop would not have run meanwhile.
    assert ticks[0] > 1000 and tracker.last_call_ms > 1.0
