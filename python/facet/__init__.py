"""facet: a B-Rep world model of a robot's table, kept valid from view to view.

    import numpy as np, facet
    tracker = facet.Tracker("calib/tracker_sr300.json", camera=facet.Camera.from_K(K, 640, 480))
    report = tracker.integrate(depth=depth_u16, T_world_cam=T, depth_scale=0.0001)
    print(report.added, report.validated, report.removed, report.occluded, len(tracker.world))

The classes and functions are the C++ library's (facet/tracker/tracker.hpp and the modules below it);
docs/python.md says what each takes and returns. Errors are facet.Error, with .code.
"""
from ._facet import (  # noqa: F401
    BRep,
    Camera,
    Error,
    Face,
    Planner,
    Projector,
    Recognition,
    Recognizer,
    Tracker,
    ViewReport,
    __version__,
    classify,
    load_depth_png,
    load_pose,
    reconstruct,
)
from . import brep  # noqa: F401

__all__ = ["BRep", "Camera", "Error", "Face", "Planner", "Projector", "Recognition", "Recognizer", "Tracker",
           "ViewReport", "brep", "classify", "load_depth_png", "load_pose", "reconstruct"]
