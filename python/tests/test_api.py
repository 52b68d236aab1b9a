"""The rest of the module on real data: reconstruct, classify, brep files, the recogniser, the planner;
no reference leak over 1,000 integrates; the stubs name what the module has."""
import ast
import gc
import pathlib
import sys
import tracemalloc

import numpy as np
import pytest

import facet
from conftest import ROOT

TEST_DATA = ROOT / "tests" / "data"


def test_reconstruct_a_real_frame(apc_frames, apc_camera):
    depth, T = apc_frames[0]
    current, info = facet.reconstruct(depth=depth, camera=apc_camera, depth_scale=0.0001, T_world_cam=T)
    assert len(current) >= 5 and current.validate() == []
    assert 0.2 < info["coverage"] <= 1.0 and info["labels"].shape == (480, 640)
    face = current.faces[0]
    assert face.outer.shape[1] == 3 and np.isclose(np.linalg.norm(face.normal), 1.0)
    assert np.allclose(face.outer @ face.normal, face.offset_m, atol=6e-3)


def test_classify_a_world_against_itself_validates_it():
    world = facet.brep.load(TEST_DATA / "world_box.json")
    T = facet.load_pose(TEST_DATA / "pose_oblique.txt")
    changes = facet.classify(world, world, T, sensor=ROOT / "calib" / "ensenso_n10.json")
    assert changes["validated"] and not changes["removed"] and not changes["added"]


def test_brep_files_round_trip(tmp_path):
    world = facet.brep.load(TEST_DATA / "world_box.json")
    facet.brep.save(world, tmp_path / "w.json")
    again = facet.brep.load(tmp_path / "w.json")
    assert again.to_json() == world.to_json() and facet.brep.validate(again) == []
    assert facet.brep.from_json(world.to_json()).face_ids == world.face_ids
    with pytest.raises(facet.Error, match="broken_hole_outside.json"):
        facet.brep.load(TEST_DATA / "broken_hole_outside.json")


def test_recognizer_finds_the_box():
    recognizer = facet.Recognizer(TEST_DATA / "recog_objects")
    found = recognizer.recognize(facet.brep.load(TEST_DATA / "world_box.json"))
    assert [r.model for r in found] == ["cube_100"]
    assert np.allclose(found[0].T_world_model[:3, 3], 0.0, atol=2e-3) and found[0].explained_faces


def test_planner_picks_a_reachable_view():
    world = facet.brep.load(TEST_DATA / "world_box.json")
    planner = facet.Planner(ROOT / "calib", world, candidates={"count": 8}, objects=TEST_DATA / "recog_objects")
    assert 1 <= len(planner.candidates) <= 8
    plan = planner.plan(world)
    assert plan["best"] is not None and plan["reason"] and len(plan["scores"]) == len(planner.candidates)
    c = planner.candidates[plan["best"]]
    assert c["T_world_cam"].shape == (4, 4) and c["q_rad"].shape == (7,)


def small_tracker():
    """A 64 x 48 camera looking straight down at a table 0.8 m below: many cheap views."""
    camera = facet.Camera(64, 48, 60.0, 60.0, 31.5, 23.5)
    tracker = facet.Tracker({"registration": {"enabled": False}}, camera=camera)
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = 0.8
    return tracker, np.full((48, 64), 0.8, np.float32), T


def test_no_reference_leak_over_1000_integrates():
    tracker, depth, T = small_tracker()
    for _ in range(50):
        tracker.integrate(depth=depth, T_world_cam=T)
    gc.collect()
    refs = (sys.getrefcount(depth), sys.getrefcount(T), sys.getrefcount(tracker))
    objects = len(gc.get_objects())
    tracemalloc.start()
    start = tracemalloc.take_snapshot()
    for _ in range(1000):
        r = tracker.integrate(depth=depth, T_world_cam=T)
        _ = (r.added, r.validated, r.deleted, r.registration, r.timings_ms, tracker.world.faces)
    del r, _
    gc.collect()
    grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(start, "filename"))
    tracemalloc.stop()
    assert (sys.getrefcount(depth), sys.getrefcount(T), sys.getrefcount(tracker)) == refs
    assert len(gc.get_objects()) - objects < 50
    assert grown < 64 * 1024, f"Python memory grew by {grown} bytes over 1,000 integrates"
    assert tracker.views == 1050 and tracker.world.validate() == []


def test_stubs_name_what_the_module_has():
    stub = ast.parse((pathlib.Path(facet.__file__).parent / "_facet.pyi").read_text())
    module = facet._facet
    names = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    public = {n for n in dir(module) if not n.startswith("__")}
    assert names == public, f"only in the stubs: {names - public}; only in the module: {public - names}"
    for cls in (n for n in stub.body if isinstance(n, ast.ClassDef)):
        stubbed = {f.name for f in cls.body if isinstance(f, ast.FunctionDef)} | {
            f.target.id for f in cls.body if isinstance(f, ast.AnnAssign)}
        stubbed.discard("__init__")
        have = {n for n in dir(getattr(module, cls.name)) if not n.startswith("_") or n == "__len__"}
        if cls.name != "Error":
            assert stubbed - {"__len__"} == have - {"__len__"}, f"{cls.name}: {stubbed ^ have}"
