// facet.Camera, facet.BRep, facet.Face and the facet.brep functions.
#include <fmt/format.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.hpp"
#include "convert.hpp"
#include "facet/brep/brep.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::python {
namespace {

// A face as Python reads it: its plane and facts, its outer loop and holes as N × 3 arrays (metres).
struct FaceView {
  brep::FaceId id = 0;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double offset_m = 0, area_m2 = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::uint64_t support = 0;
  bool working_surface = false;
  std::optional<std::uint32_t> hypothesis;
  std::vector<Eigen::Vector3d> outer;
  std::vector<std::vector<Eigen::Vector3d>> holes;
};

FaceView faceView(const brep::BRep& b, const brep::Face& f) {
  FaceView v{f.id,
             f.plane.normal,
             f.plane.offset_m,
             f.area_m2,
             f.centroid,
             f.support,
             f.working_surface,
             f.hypothesis,
             b.loopPoints(f.outer),
             {}};
  for (const brep::Index h : f.holes) v.holes.push_back(b.loopPoints(h));
  return v;
}

py::array_t<double> vec3(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  for (int k = 0; k < 3; ++k) a.mutable_at(k) = v[k];
  return a;
}

std::vector<std::string> violations(const brep::BRep& b) {
  std::vector<std::string> out;
  for (const auto& v : b.validate())
    out.push_back(fmt::format("{}: face {}: {}", brep::toString(v.kind), v.face, v.message));
  return out;
}

void bindCamera(py::module_& m) {
  py::class_<sensor::PinholeCamera>(m, "Camera", "A pinhole camera: u = fx x / z + cx, v = fy y / z + cy (pixels).")
      .def(py::init([](int width, int height, double fx, double fy, double cx, double cy) {
             sensor::PinholeCamera c{.width = width, .height = height, .fx = fx, .fy = fy, .cx = cx, .cy = cy};
             c.check();
             return c;
           }),
           py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"))
      .def_static(
          "from_K",
          [](py::handle K, int width, int height) {
            const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(K);
            if (!a || a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) throw Error("K: expected a 3 x 3 array");
            sensor::PinholeCamera c{.width = width,
                                    .height = height,
                                    .fx = a.at(0, 0),
                                    .fy = a.at(1, 1),
                                    .cx = a.at(0, 2),
                                    .cy = a.at(1, 2)};
            c.check();
            return c;
          },
          py::arg("K"), py::arg("width"), py::arg("height"), "The camera of a 3 x 3 matrix K and an image size.")
      .def_readonly("width", &sensor::PinholeCamera::width)
      .def_readonly("height", &sensor::PinholeCamera::height)
      .def_readonly("fx", &sensor::PinholeCamera::fx)
      .def_readonly("fy", &sensor::PinholeCamera::fy)
      .def_readonly("cx", &sensor::PinholeCamera::cx)
      .def_readonly("cy", &sensor::PinholeCamera::cy)
      .def("__eq__", [](const sensor::PinholeCamera& a, const sensor::PinholeCamera& b) { return a == b; })
      .def("__repr__", [](const sensor::PinholeCamera& c) {
        return fmt::format("facet.Camera({} x {}, fx {}, fy {}, cx {}, cy {})", c.width, c.height, c.fx, c.fy, c.cx,
                           c.cy);
      });
}

void bindFace(py::module_& m) {
  py::class_<FaceView>(m, "Face", "One planar face of a B-Rep (a copy: changing the B-Rep does not change it).")
      .def_readonly("id", &FaceView::id)
      .def_property_readonly("normal", [](const FaceView& f) { return vec3(f.normal); })
      .def_readonly("offset_m", &FaceView::offset_m, "the plane: normal . x = offset_m")
      .def_readonly("area_m2", &FaceView::area_m2)
      .def_property_readonly("centroid", [](const FaceView& f) { return vec3(f.centroid); })
      .def_readonly("support", &FaceView::support, "measured points supporting it")
      .def_readonly("working_surface", &FaceView::working_surface)
      .def_readonly("hypothesis", &FaceView::hypothesis)
      .def_property_readonly(
          "outer", [](const FaceView& f) { return pointsToArray(f.outer); }, "N x 3, metres")
      .def_property_readonly(
          "holes",
          [](const FaceView& f) {
            py::list out;
            for (const auto& h : f.holes) out.append(pointsToArray(h));
            return out;
          },
          "a list of N x 3 arrays")
      .def("__repr__", [](const FaceView& f) {
        return fmt::format("facet.Face(id {}, {:.4f} m2, {} holes)", f.id, f.area_m2, f.holes.size());
      });
}

void bindBrepClass(py::module_& m) {
  py::class_<brep::BRep>(m, "BRep", "A boundary representation: planar faces with holes, half-edges, vertices.")
      .def(py::init<>())
      .def_property_readonly("faces",
                             [](const brep::BRep& b) {
                               std::vector<FaceView> out;
                               for (const auto& f : b.faces()) out.push_back(faceView(b, f));
                               return out;
                             })
      .def(
          "face", [](const brep::BRep& b, brep::FaceId id) { return faceView(b, b.face(id)); }, py::arg("id"))
      .def_property_readonly("face_ids",
                             [](const brep::BRep& b) {
                               std::vector<brep::FaceId> ids;
                               for (const auto& f : b.faces()) ids.push_back(f.id);
                               return ids;
                             })
      .def("__len__", [](const brep::BRep& b) { return b.faces().size(); })
      .def(
          "to_json", [](const brep::BRep& b) { return brep::toJson(b); }, "the B-Rep file's JSON document")
      .def("validate", &violations, "the validity check's violations (empty: valid)")
      .def(
          "transformed", [](const brep::BRep& b, py::handle T) { return b.transformed(poseFromArray(T, "T")); },
          py::arg("T"))
      .def("__repr__", [](const brep::BRep& b) { return fmt::format("facet.BRep({} faces)", b.faces().size()); });
}

}  // namespace

void bindBrep(py::module_& m) {
  bindCamera(m);
  bindFace(m);
  bindBrepClass(m);
  m.def(
      "_brep_load", [](py::handle path) { return brep::load(pathFrom(path, "path")); }, py::arg("path"));
  m.def(
      "_brep_save", [](const brep::BRep& b, py::handle path) { brep::save(b, pathFrom(path, "path")); },
      py::arg("brep"), py::arg("path"));
  m.def("_brep_validate", &violations, py::arg("brep"));
  m.def(
      "_brep_from_json", [](const std::string& text) { return brep::fromJson(text); }, py::arg("text"));
}

}  // namespace facet::python
