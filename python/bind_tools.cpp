// facet.reconstruct, facet.classify, facet.Projector, facet.Recognizer and facet.Planner.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "convert.hpp"
#include "facet/brep/database.hpp"
#include "facet/change/change.hpp"
#include "facet/change/params_json.hpp"
#include "facet/core/error.hpp"
#include "facet/gpu/projector.hpp"
#include "facet/nbv/params_json.hpp"
#include "facet/nbv/planner.hpp"
#include "facet/recog/params_json.hpp"
#include "facet/recog/recognizer.hpp"
#include "facet/recon/io.hpp"
#include "facet/recon/params_json.hpp"
#include "facet/recon/reconstruct.hpp"
#include "facet/robot/reach.hpp"

namespace facet::python {
namespace {

using ProjectorPtr = std::shared_ptr<gpu::Projector>;

ProjectorPtr makeProjector(bool cpu, bool cpu_fallback) {
  gpu::ProjectorOptions o;
  o.backend = cpu ? gpu::Backend::kCpu : gpu::Backend::kVulkan;
  o.cpu_fallback = cpu_fallback;
  py::gil_scoped_release release;
  return ProjectorPtr(gpu::makeProjector(o));
}

ProjectorPtr projectorOr(const py::object& projector) {
  return projector.is_none() ? makeProjector(false, false) : projector.cast<ProjectorPtr>();
}

sensor::SensorConfig sensorFrom(const py::object& sensor_file, const py::object& camera) {
  sensor::SensorConfig s =
      sensor_file.is_none() ? sensor::nominalEnsensoN10() : sensor::loadSensorConfig(pathFrom(sensor_file, "sensor"));
  if (!camera.is_none()) {
    s.camera = sensor::StereoCamera::rectified(camera.cast<sensor::PinholeCamera>(), s.camera.baseline_m());
  }
  return s;
}

py::tuple reconstruct(const py::object& depth, const py::object& cloud, const sensor::PinholeCamera& camera,
                      double depth_scale, const py::object& params, const py::object& T_world_cam) {
  const Measurement m = measurementFromArrays(depth, cloud, camera, depth_scale);
  const recon::ReconstructParams p =
      params.is_none() ? recon::ReconstructParams{} : recon::paramsFromJson(toJson(params, "params"), "params");
  std::optional<Eigen::Isometry3d> T;
  if (!T_world_cam.is_none()) T = poseFromArray(T_world_cam, "T_world_cam");
  recon::ReconstructResult r;
  {
    py::gil_scoped_release release;
    r = recon::reconstruct(m.cloud(camera), p, std::nullopt, T);
  }
  py::array_t<std::uint32_t> labels({r.height, r.width});
  std::copy(r.labels.begin(), r.labels.end(), labels.mutable_data());
  py::dict info;
  info["coverage"] = r.coverage;
  info["measured_px"] = r.measured_px;
  info["dropped_small"] = r.dropped_small;
  info["dropped_invalid"] = r.dropped_invalid;
  info["segment_ms"] = r.segment_ms;
  info["faces_ms"] = r.faces_ms;
  info["labels"] = labels;
  return py::make_tuple(std::move(r.brep), info);
}

py::object classify(const brep::BRep& world, const brep::BRep& current, const py::object& T_world_cam,
                    const py::object& camera, const py::object& sensor_file, const py::object& params,
                    const py::object& depth, double depth_scale, const py::object& projector) {
  const sensor::SensorConfig s = sensorFrom(sensor_file, camera);
  const Eigen::Isometry3d T = poseFromArray(T_world_cam, "T_world_cam");
  const change::ChangeParams p =
      params.is_none() ? change::ChangeParams{} : change::paramsFromJson(toJson(params, "params"), "params");
  std::optional<Measurement> m;
  if (!depth.is_none()) m = measurementFromArrays(depth, py::none(), s.camera.left, depth_scale);
  const ProjectorPtr proj = projectorOr(projector);
  change::ChangeSet changes;
  {
    py::gil_scoped_release release;
    const auto [pw, pc] = proj->projectPair(world, current, s.camera, T, s.limits);
    std::vector<float> measured;
    if (m) recon::depthOf(m->cloud(s.camera.left), measured);
    change::ChangeDetector(p).classify(world, current, pw, pc, measured, changes);
  }
  return fromJson(changes.toJson());
}

// The planner with what it refers to: the arm, the database its hypotheses name, the projector.
struct Planner {
  ProjectorPtr projector;
  robot::RobotSetup robot;
  brep::ObjectDatabase database;
  std::unique_ptr<nbv::Planner> planner;
};

std::unique_ptr<Planner> makePlanner(const py::object& robot_dir, const brep::BRep& table,
                                     const py::object& sensor_file, const py::object& camera,
                                     const py::object& candidates, const py::object& params, const py::object& objects,
                                     const py::object& projector) {
  auto p = std::make_unique<Planner>();
  p->projector = projectorOr(projector);
  p->robot = robot::loadRobotSetup(pathFrom(robot_dir, "robot_dir"));
  if (!objects.is_none()) p->database = brep::ObjectDatabase::load(pathFrom(objects, "objects"));
  const sensor::SensorConfig s = sensorFrom(sensor_file, camera);
  const nbv::CandidateParams cp = candidates.is_none()
                                      ? nbv::CandidateParams{}
                                      : nbv::candidateParamsFromJson(toJson(candidates, "candidates"), "candidates");
  const nbv::PlannerParams pp =
      params.is_none() ? nbv::PlannerParams{} : nbv::paramsFromJson(toJson(params, "params"), "params");
  py::gil_scoped_release release;
  p->planner = std::make_unique<nbv::Planner>(pp, nbv::reachableCandidates(p->robot, table, s.limits, cp), p->robot, s,
                                              *p->projector);
  return p;
}

py::list candidatesOf(const Planner& p) {
  py::list out;
  for (const auto& c : p.planner->candidates()) {
    py::dict d;
    d["label"] = c.label;
    d["T_world_cam"] = poseToArray(c.T_world_cam);
    d["q_rad"] = vectorToArray(c.q_rad);
    d["target"] = vectorToArray(c.target);
    out.append(d);
  }
  return out;
}

py::dict plan(Planner& p, const brep::BRep& world, const std::vector<recog::Recognition>& recognitions,
              const py::object& q_now) {
  Eigen::VectorXd q = p.planner->candidates().front().q_rad;
  if (!q_now.is_none()) {
    const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(q_now);
    if (!a || a.ndim() != 1 || a.shape(0) != q.size()) {
      throw Error(fmt::format("q_now: expected {} joint angles (radians)", q.size()));
    }
    q = Eigen::Map<const Eigen::VectorXd>(a.data(), q.size());
  }
  nbv::Plan r;
  {
    py::gil_scoped_release release;
    r = p.planner->plan(nbv::PlanInputs{world, recognitions, p.database, q});
  }
  py::dict d;
  d["best"] = r.best ? py::cast(*r.best) : py::none();
  d["stop"] = r.stop;
  d["reason"] = r.reason;
  d["waiting_faces"] = r.waiting_faces;
  d["unrecognised_faces"] = r.unrecognised_faces;
  d["predicted_faces"] = r.predicted_faces;
  d["unseen_table_share"] = r.unseen_table_share;
  py::list scores;
  for (const auto& s : r.scores) scores.append(s.excluded ? py::float_(-1.0) : py::float_(s.total));
  d["scores"] = scores;
  d["render_ms"] = r.render_ms;
  d["score_ms"] = r.score_ms;
  return d;
}

void bindPlanner(py::module_& m) {
  py::class_<Planner>(m, "Planner", "Next-best view: reachable candidate views scored on the GPU (nbv::Planner).")
      .def(py::init(&makePlanner), py::arg("robot_dir"), py::arg("table"), py::kw_only(),
           py::arg("sensor") = py::none(), py::arg("camera") = py::none(), py::arg("candidates") = py::none(),
           py::arg("params") = py::none(), py::arg("objects") = py::none(), py::arg("projector") = py::none())
      .def_property_readonly("candidates", &candidatesOf)
      .def(
          "observe",
          [](Planner& p, const brep::BRep& world_after, const py::object& T) {
            const Eigen::Isometry3d pose = poseFromArray(T, "T_world_cam");
            py::gil_scoped_release release;
            p.planner->observe(world_after, pose);
          },
          py::arg("world_after"), py::arg("T_world_cam"))
      .def("plan", &plan, py::arg("world"), py::arg("recognitions") = std::vector<recog::Recognition>{},
           py::arg("q_now") = py::none());
}

void bindRecognizer(py::module_& m) {
  py::class_<recog::Recognizer>(m, "Recognizer", "Objects of the database recognised in a scene B-Rep.")
      .def(py::init([](const py::object& objects, const py::object& params) {
             const recog::RecognizerParams p = params.is_none()
                                                   ? recog::RecognizerParams{}
                                                   : recog::paramsFromJson(toJson(params, "params"), "params");
             return recog::Recognizer(brep::ObjectDatabase::load(pathFrom(objects, "objects")), p);
           }),
           py::arg("objects"), py::arg("params") = py::none())
      .def(
          "recognize",
          [](const recog::Recognizer& r, const brep::BRep& scene) {
            py::gil_scoped_release release;
            return r.recognize(scene);
          },
          py::arg("scene"))
      .def(
          "track",
          [](recog::Recognizer& r, const brep::BRep& scene) {
            py::gil_scoped_release release;
            return r.track(scene);
          },
          py::arg("scene"))
      .def_property_readonly("models", [](const recog::Recognizer& r) { return r.database().names(); });
}

}  // namespace

void bindTools(py::module_& m) {
  py::class_<gpu::Projector, ProjectorPtr>(m, "Projector", "The projection phi on Vulkan (lavapipe) or the CPU.")
      .def(py::init(&makeProjector), py::kw_only(), py::arg("cpu") = false, py::arg("cpu_fallback") = false)
      .def_property_readonly("device", &gpu::Projector::deviceName);
  m.def("reconstruct", &reconstruct, py::arg("depth") = py::none(), py::arg("cloud") = py::none(), py::kw_only(),
        py::arg("camera"), py::arg("depth_scale") = 0.001, py::arg("params") = py::none(),
        py::arg("T_world_cam") = py::none());
  m.def("classify", &classify, py::arg("world"), py::arg("current"), py::arg("T_world_cam"),
        py::arg("camera") = py::none(), py::kw_only(), py::arg("sensor") = py::none(), py::arg("params") = py::none(),
        py::arg("depth") = py::none(), py::arg("depth_scale") = 0.001, py::arg("projector") = py::none());
  m.def(
      "load_depth_png",
      [](py::handle path) {
        const recon::DepthImage16 img = recon::loadDepthPng(pathFrom(path, "path"));
        py::array_t<std::uint16_t> a({img.height, img.width});
        std::copy(img.data.begin(), img.data.end(), a.mutable_data());
        return a;
      },
      py::arg("path"), "A 16-bit depth PNG as an H x W uint16 array (0 = nothing measured).");
  m.def(
      "load_pose", [](py::handle path) { return poseToArray(recon::loadPoseTxt(pathFrom(path, "path"))); },
      py::arg("path"), "A pose file (four lines of four numbers) as a 4 x 4 array.");
  bindRecognizer(m);
  bindPlanner(m);
}

}  // namespace facet::python
