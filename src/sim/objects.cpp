// The simulation's object database: 25 prisms, boxes and extruded profiles, saved as B-Rep JSON.
#include "facet/sim/objects.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "core/paths.hpp"
#include "core/json_util.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::sim {
namespace {

using brep::Polygon2;
using brep::Ring2;
namespace shapes = brep::shapes;

ObjectModel finish(std::string name, std::string description, const std::vector<brep::FaceInput>& faces) {
  ObjectModel m;
  m.name = std::move(name);
  m.description = std::move(description);
  std::vector<brep::FaceInput> numbered = faces;
  for (std::size_t i = 0; i < numbered.size(); ++i) numbered[i].id = static_cast<brep::FaceId>(i);
  m.brep = brep::BRep::build(numbered);
  const auto violations = m.brep.validate();
  if (!violations.empty()) throw Error(fmt::format("object '{}': {}", m.name, violations.front().message));
  for (const auto& v : m.brep.vertices()) {
    m.radius_m = std::max(m.radius_m, v.position.head<2>().norm());
    m.height_m = std::max(m.height_m, v.position.z());
  }
  return m;
}

ObjectModel prismObject(std::string name, std::string description, const Polygon2& footprint, double h) {
  return finish(std::move(name), std::move(description), shapes::prism(footprint, h));
}

// A profile in the x-z plane (x along the object, second coordinate up, counter-clockwise), extruded
// by `width_m` along y and centred on it: stairs, wedges, brackets lying on the table.
ObjectModel extrudedProfile(std::string name, std::string description, Ring2 profile, double width_m) {
  double cx = 0;
  for (const auto& p : profile) cx += p.x() / static_cast<double>(profile.size());
  for (auto& p : profile) p.x() -= cx;
  // Rx(90°) maps the profile's y onto +z and the extrusion axis onto −y.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0, width_m / 2, 0);
  return finish(std::move(name), std::move(description), shapes::prism(Polygon2{profile, {}}, width_m, T));
}

Ring2 offsetRing(Ring2 ring, double dx, double dy) {
  for (auto& p : ring) p += Eigen::Vector2d(dx, dy);
  return ring;
}

Ring2 crossShape(double w, double t) {
  const double a = w / 2, b = t / 2;
  return {{b, -a}, {b, -b}, {a, -b}, {a, b}, {b, b}, {b, a}, {-b, a}, {-b, b}, {-a, b}, {-a, -b}, {-b, -b}, {-b, -a}};
}

Ring2 reversed(Ring2 r) {
  std::reverse(r.begin(), r.end());
  return r;
}

}  // namespace

std::vector<ObjectModel> builtinObjects() {
  std::vector<ObjectModel> o;
  o.push_back(finish("cube_60", "cube 60 mm, convex, symmetric, 6 faces", shapes::box({0.06, 0.06, 0.06})));
  o.push_back(finish("box_flat", "flat box 160 x 100 x 40 mm, convex", shapes::box({0.16, 0.10, 0.04})));
  o.push_back(finish("box_tall", "tall box 60 x 60 x 160 mm, convex", shapes::box({0.06, 0.06, 0.16})));
  o.push_back(finish("box_long", "long bar 240 x 60 x 60 mm, convex", shapes::box({0.24, 0.06, 0.06})));
  o.push_back(finish("panel", "standing board 200 x 40 x 180 mm, convex (occludes what is behind it)",
                     shapes::box({0.20, 0.04, 0.18})));
  o.push_back(prismObject("l_block", "L-block, concave, asymmetric, 8 faces",
                          Polygon2{shapes::lShape(0.14, 0.10, 0.045), {}}, 0.06));
  o.push_back(prismObject("t_block", "T-block, concave, mirror-symmetric, 10 faces",
                          Polygon2{shapes::tShape(0.15, 0.12, 0.045), {}}, 0.06));
  o.push_back(prismObject("u_block", "U-block, concave, 10 faces",
                          Polygon2{shapes::uShape(0.15, 0.12, 0.045), {}}, 0.08));
  o.push_back(prismObject("cross", "cross, concave, 4-fold symmetric, 14 faces", Polygon2{crossShape(0.16, 0.055), {}},
                          0.05));
  o.push_back(extrudedProfile("stairs_3", "three steps, concave, 10 faces",
                              {{0, 0}, {0.15, 0}, {0.15, 0.09}, {0.10, 0.09}, {0.10, 0.06}, {0.05, 0.06}, {0.05, 0.03},
                               {0, 0.03}},
                              0.10));
  o.push_back(extrudedProfile("stairs_2", "two steps, concave, 8 faces",
                              {{0, 0}, {0.12, 0}, {0.12, 0.08}, {0.06, 0.08}, {0.06, 0.04}, {0, 0.04}}, 0.12));
  o.push_back(prismObject("frame_square", "square frame with a through hole, faces with holes, 10 faces",
                          Polygon2{shapes::rectangle(0.16, 0.16), {reversed(shapes::rectangle(0.08, 0.08))}}, 0.045));
  o.push_back(prismObject("frame_rect", "rectangular frame with an off-centre hole, 10 faces",
                          Polygon2{shapes::rectangle(0.20, 0.13), {reversed(offsetRing(shapes::rectangle(0.10, 0.06), 0.02, 0))}},
                          0.05));
  o.push_back(prismObject("block_slot", "block with a through slot, faces with holes, 10 faces",
                          Polygon2{shapes::rectangle(0.16, 0.10), {reversed(shapes::rectangle(0.09, 0.03))}}, 0.06));
  o.push_back(prismObject("tri_prism", "triangular prism, convex, 5 faces", Polygon2{shapes::regularPolygon(3, 0.08), {}},
                          0.06));
  o.push_back(prismObject("pent_prism", "pentagonal prism, convex, 7 faces", Polygon2{shapes::regularPolygon(5, 0.065), {}},
                          0.07));
  o.push_back(prismObject("hex_prism", "hexagonal prism, convex, 8 faces", Polygon2{shapes::regularPolygon(6, 0.06), {}},
                          0.08));
  o.push_back(prismObject("oct_prism", "octagonal prism, convex, 10 faces", Polygon2{shapes::regularPolygon(8, 0.07), {}},
                          0.06));
  o.push_back(prismObject("prism_12", "12-sided prism (a round part), 14 faces", Polygon2{shapes::regularPolygon(12, 0.07), {}},
                          0.10));
  o.push_back(prismObject("prism_16", "16-sided prism (a round part), 18 faces", Polygon2{shapes::regularPolygon(16, 0.065), {}},
                          0.12));
  o.push_back(prismObject("prism_28", "28-sided disc (a round part), 30 faces", Polygon2{shapes::regularPolygon(28, 0.08), {}},
                          0.05));
  o.push_back(prismObject("ring_12", "12-sided ring with a through hole, 26 faces",
                          Polygon2{shapes::regularPolygon(12, 0.085), {reversed(shapes::regularPolygon(12, 0.04))}}, 0.04));
  o.push_back(extrudedProfile("wedge", "wedge (ramp), convex, asymmetric, 5 faces", {{0, 0}, {0.16, 0}, {0, 0.07}}, 0.10));
  o.push_back(extrudedProfile("bracket", "angle bracket lying on its side, concave, 8 faces",
                              {{0, 0}, {0.14, 0}, {0.14, 0.035}, {0.04, 0.035}, {0.04, 0.10}, {0, 0.10}}, 0.09));
  o.push_back(prismObject("z_block", "Z-block, concave, point-symmetric, 10 faces",
                          Polygon2{{{-0.08, -0.06}, {0.03, -0.06}, {0.03, 0.015}, {0.08, 0.015}, {0.08, 0.06},
                                    {-0.03, 0.06}, {-0.03, -0.015}, {-0.08, -0.015}},
                                   {}},
                          0.055));
  return o;
}

void saveObjects(const std::vector<ObjectModel>& objects, const std::filesystem::path& folder) {
  std::filesystem::create_directories(folder);
  nlohmann::json index;
  index["format"] = "facet.objects/1";
  index["comment"] = "Object database of the simulation (facet::sim::builtinObjects). One B-Rep file per object, "
                     "named by the object; object frame: resting on z = 0, metres.";
  index["objects"] = nlohmann::json::array();
  for (const auto& m : objects) {
    brep::save(m.brep, folder / (m.name + ".json"));
    index["objects"].push_back({{"name", m.name}, {"description", m.description}, {"faces", m.brep.faces().size()},
                                {"radius_m", m.radius_m}, {"height_m", m.height_m}});
  }
  json::writeFileAtomic(folder / "index.json", index.dump(2) + "\n");
}

std::vector<ObjectModel> loadObjects(const std::filesystem::path& folder) {
  const auto index_path = folder / "index.json";
  const nlohmann::json index = json::readFile(index_path);
  const auto& list = json::field(index, "objects", index_path.string());
  if (!list.is_array()) throw Error(fmt::format("{}: 'objects' must be an array", index_path.string()));
  std::vector<ObjectModel> out;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string ctx = fmt::format("{}: objects[{}]", index_path.string(), i);
    ObjectModel m;
    m.name = json::field(list[i], "name", ctx).get<std::string>();
    m.description = list[i].value("description", "");
    m.brep = brep::load(folder / (m.name + ".json"));
    const auto violations = m.brep.validate();
    if (!violations.empty())
      throw Error(fmt::format("{}: invalid B-Rep: {}", (folder / (m.name + ".json")).string(), violations.front().message));
    for (const auto& v : m.brep.vertices()) {
      m.radius_m = std::max(m.radius_m, v.position.head<2>().norm());
      m.height_m = std::max(m.height_m, v.position.z());
    }
    out.push_back(std::move(m));
  }
  return out;
}

const ObjectModel& findObject(const std::vector<ObjectModel>& objects, const std::string& name) {
  for (const auto& m : objects) {
    if (m.name == name) return m;
  }
  throw Error(fmt::format("unknown object model '{}' (not in the object database)", name));
}

std::vector<brep::FaceInput> visibleFaceInputs(const brep::BRep& model) {
  std::vector<brep::FaceInput> out;
  for (auto& f : model.faceInputs()) {
    const Eigen::Vector3d n = f.plane ? f.plane->normal : brep::newellNormal(f.outer);
    double z_max = 0;
    for (const auto& p : f.outer) z_max = std::max(z_max, std::abs(p.z()));
    const bool bottom = n.z() < -0.999 && z_max < 1e-9;
    if (!bottom) out.push_back(std::move(f));
  }
  return out;
}

std::filesystem::path defaultDataDir() {
  return paths::findShipped("FACET_DATA_DIR", "data", std::filesystem::path("objects") / "index.json");
}

}  // namespace facet::sim
