// facet.Tracker (SceneTracker), facet.ViewReport and facet.Recognition.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <chrono>

#include "bindings.hpp"
#include "convert.hpp"
#include "facet/brep/database.hpp"
#include "facet/core/error.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/tracker/tracker.hpp"
#include "facet/tracker/working_surface.hpp"

namespace facet::python {
namespace {

// The tracker with what the binding adds: the time its last integrate spent in C++ (the cloud made
// from the arrays and SceneTracker::integrate), so that the Python path's overhead can be measured.
struct Tracker {
  SceneTracker tracker;
  double last_call_ms = 0.0;
};

TrackerConfig configFrom(const py::object& config, bool recorded_sequence) {
  if (config.is_none()) return recorded_sequence ? TrackerConfig::forRecordedSequence() : TrackerConfig{};
  if (recorded_sequence) throw Error("recorded_sequence=True is the configuration when config is None; give one");
  if (py::isinstance<py::dict>(config)) return TrackerConfig::fromJson(toJson(config, "config"), ".", "config");
  return TrackerConfig::fromFile(pathFrom(config, "config"));
}

std::unique_ptr<Tracker> makeTracker(const py::object& config, const py::object& objects, const py::object& camera,
                                     const py::object& table, const py::object& cpu, bool recorded_sequence) {
  TrackerConfig c = configFrom(config, recorded_sequence);
  if (!camera.is_none()) {
    c.sensor.camera =
        sensor::StereoCamera::rectified(camera.cast<sensor::PinholeCamera>(), c.sensor.camera.baseline_m());
  }
  if (!table.is_none()) c.working_surface = workingSurfaceFromFile(pathFrom(table, "table"));
  if (!cpu.is_none()) c.projector.backend = cpu.cast<bool>() ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  brep::ObjectDatabase database;
  if (!objects.is_none()) database = brep::ObjectDatabase::load(pathFrom(objects, "objects"));
  c.recognize = c.recognize || !database.empty();
  py::gil_scoped_release release;
  return std::make_unique<Tracker>(Tracker{SceneTracker(std::move(c), std::move(database))});
}

ViewReport integrate(Tracker& t, const py::object& depth, const py::object& cloud, const py::object& T_world_cam,
                     const py::object& intrinsics, double depth_scale, const py::object& time_s) {
  const sensor::PinholeCamera& camera = t.tracker.config().sensor.camera.left;
  if (!intrinsics.is_none() && !(intrinsics.cast<sensor::PinholeCamera>() == camera)) {
    throw Error(
        fmt::format("intrinsics: not the tracker's camera ({} x {}, fx {}); a tracker keeps its camera "
                    "(give camera= when making it)",
                    camera.width, camera.height, camera.fx));
  }
  const Measurement m = measurementFromArrays(depth, cloud, camera, depth_scale);
  const Eigen::Isometry3d T = poseFromArray(T_world_cam, "T_world_cam");
  const double time = time_s.is_none() ? static_cast<double>(t.tracker.views()) : time_s.cast<double>();
  py::gil_scoped_release release;
  const auto t0 = std::chrono::steady_clock::now();
  ViewReport r = t.tracker.integrate(m.cloud(camera), T, {}, time);
  t.last_call_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void bindRecognition(py::module_& m) {
  py::class_<recog::Recognition>(m, "Recognition", "A recognised object: a model of the database placed in the world.")
      .def_property_readonly("id", [](const recog::Recognition& r) { return r.hypothesis.id; })
      .def_property_readonly("model", [](const recog::Recognition& r) { return r.hypothesis.model; })
      .def_property_readonly("T_world_model",
                             [](const recog::Recognition& r) { return poseToArray(r.hypothesis.T_world_model); })
      .def_property_readonly("coverage", [](const recog::Recognition& r) { return r.score.coverage; })
      .def_readonly("views", &recog::Recognition::views)
      .def_readonly("explained_faces", &recog::Recognition::explained_faces)
      .def("to_dict", [](const recog::Recognition& r) { return fromJson(recog::recognitionsToJson({r}).at(0)); })
      .def("__repr__", [](const recog::Recognition& r) {
        return fmt::format("facet.Recognition({} '{}', coverage {:.2f}, {} views)", r.hypothesis.id, r.hypothesis.model,
                           r.score.coverage, r.views);
      });
}

py::list deletions(const ViewReport& r) {
  py::list out;
  for (const auto& d : r.update.deleted) {
    py::dict e;
    e["face"] = d.face;
    e["rule"] = update::toString(d.rule);
    e["hypothesis"] = d.hypothesis ? py::cast(*d.hypothesis) : py::none();
    out.append(e);
  }
  return out;
}

void bindViewReport(py::module_& m) {
  py::class_<ViewReport>(m, "ViewReport", "What one integrate did: the four sets, the update, the registration.")
      .def_readonly("view", &ViewReport::view)
      .def_property_readonly(
          "added", [](const ViewReport& r) { return r.changes.added; }, "A: faces of the view")
      .def_property_readonly("validated", [](const ViewReport& r) { return r.changes.validated; })
      .def_property_readonly("removed", [](const ViewReport& r) { return r.changes.removed; })
      .def_property_readonly("occluded", [](const ViewReport& r) { return r.changes.occluded; })
      .def_property_readonly("deleted", &deletions, "[{'face', 'rule', 'hypothesis'}]")
      .def_property_readonly("inserted", [](const ViewReport& r) { return r.update.inserted; })
      .def_property_readonly("merged", [](const ViewReport& r) { return r.update.merged; })
      .def_property_readonly("registration", [](const ViewReport& r) { return fromJson(r.registration.toJson()); })
      .def_property_readonly("T_world_cam_integrated",
                             [](const ViewReport& r) { return poseToArray(r.registration.T_world_cam); })
      .def_property_readonly("timings_ms", [](const ViewReport& r) { return fromJson(r.timings.toJson()); })
      .def_readonly("world_faces", &ViewReport::world_faces)
      .def_readonly("current_faces", &ViewReport::current_faces)
      .def_readonly("coverage", &ViewReport::coverage)
      .def_readonly("correction_dropped", &ViewReport::correction_dropped)
      .def_readonly("depth_spread_m", &ViewReport::depth_spread_m)
      .def_readonly("recognitions", &ViewReport::recognitions)
      .def(
          "to_dict", [](const ViewReport& r) { return fromJson(r.toJson()); }, "ViewReport::toJson as a dict")
      .def("__repr__", [](const ViewReport& r) {
        return fmt::format("facet.ViewReport(view {}: A {} V {} R {} O {}, deleted {}, world {} faces)", r.view,
                           r.changes.added.size(), r.changes.validated.size(), r.changes.removed.size(),
                           r.changes.occluded.size(), r.update.deleted.size(), r.world_faces);
      });
}

}  // namespace

void bindTracker(py::module_& m) {
  bindRecognition(m);
  bindViewReport(m);
  py::class_<Tracker>(m, "Tracker", "SceneTracker: the world model kept from view to view (docs/python.md).")
      .def(py::init(&makeTracker), py::arg("config") = py::none(), py::kw_only(), py::arg("objects") = py::none(),
           py::arg("camera") = py::none(), py::arg("table") = py::none(), py::arg("cpu") = py::none(),
           py::arg("recorded_sequence") = false)
      .def("integrate", &integrate, py::arg("depth") = py::none(), py::arg("cloud") = py::none(), py::kw_only(),
           py::arg("T_world_cam"), py::arg("intrinsics") = py::none(), py::arg("depth_scale") = 0.001,
           py::arg("time_s") = py::none())
      .def_property_readonly(
          "world", [](const Tracker& t) { return t.tracker.world(); }, "a copy of the world model")
      .def_property_readonly("recognitions", [](const Tracker& t) { return t.tracker.recognitions(); })
      .def_property_readonly("views", [](const Tracker& t) { return t.tracker.views(); })
      .def_property_readonly("camera", [](const Tracker& t) { return t.tracker.config().sensor.camera.left; })
      .def_property_readonly("projector", [](const Tracker& t) { return t.tracker.projectorName(); })
      .def_readonly("last_call_ms", &Tracker::last_call_ms)
      .def(
          "save",
          [](const Tracker& t, py::handle path) {
            const std::string p = pathFrom(path, "path");
            py::gil_scoped_release release;
            t.tracker.save(p);
          },
          py::arg("path"))
      .def(
          "load",
          [](Tracker& t, py::handle path) {
            const std::string p = pathFrom(path, "path");
            py::gil_scoped_release release;
            t.tracker.load(p);
          },
          py::arg("path"))
      .def("state_json", [](const Tracker& t) { return t.tracker.stateJson(); })
      .def("__repr__", [](const Tracker& t) {
        return fmt::format("facet.Tracker({} views, world {} faces, {})", t.tracker.views(),
                           t.tracker.world().faces().size(), t.tracker.projectorName());
      });
}

}  // namespace facet::python
