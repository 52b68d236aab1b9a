// The simulation's object database: 25 prisms, boxes and extruded profiles, and three finely
// tessellated curved objects (a can, a mug, a bowl), saved as B-Rep JSON.
#include "facet/sim/objects.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "core/paths.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::sim {
namespace {

using brep::Polygon2;
using brep::Ring2;
namespace shapes = brep::shapes;

// A closed solid from its faces, numbered from 0 in order; throws facet::Error on an invalid one.
brep::ObjectModel finish(std::string name, std::string description, const std::vector<brep::FaceInput>& faces,
                         bool curved = false) {
  std::vector<brep::FaceInput> numbered = faces;
  for (std::size_t i = 0; i < numbered.size(); ++i) numbered[i].id = static_cast<brep::FaceId>(i);
  brep::ObjectModel m =
      brep::ObjectModel::fromBRep(std::move(name), brep::BRep::build(numbered), std::move(description), curved);
  const auto violations = m.brep.validate();
  if (!violations.empty()) throw Error(fmt::format("object '{}': {}", m.name, violations.front().message));
  return m;
}

brep::ObjectModel prismObject(std::string name, std::string description, const Polygon2& footprint, double h) {
  return finish(std::move(name), std::move(description), shapes::prism(footprint, h));
}

// A profile in the x-z plane (x along the object, second coordinate up, counter-clockwise), extruded
// by `width_m` along y and centred on it: stairs, wedges, brackets lying on the table.
brep::ObjectModel extrudedProfile(std::string name, std::string description, Ring2 profile, double width_m) {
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

// A planar face with its outward normal given; the builder orients the loop by it.
brep::FaceInput planar(std::vector<Eigen::Vector3d> outer, const Eigen::Vector3d& outward) {
  brep::FaceInput f;
  const Eigen::Vector3d n = outward.normalized();
  f.plane = brep::Plane{n, n.dot(outer.front())};
  f.outer = std::move(outer);
  return f;
}

// A regular n-gon whose first edge (from vertex n-1 to vertex 0) is centred on +x, so a wall facet
// faces +x exactly (the mug's handle is attached to it). Vertex i at angle (2i + 1)·π/n.
Ring2 facetCentredPolygon(int sides, double radius_m) {
  Ring2 ring;
  for (int i = 0; i < sides; ++i) {
    const double a = (2.0 * i + 1.0) * std::numbers::pi / sides;
    ring.emplace_back(radius_m * std::cos(a), radius_m * std::sin(a));
  }
  return ring;
}

Eigen::Vector3d at(const Eigen::Vector2d& q, double z_m) { return {q.x(), q.y(), z_m}; }

// A mug: an n-sided cylinder (closed top: a mug full to the brim reconstructs like one) with a handle
// on the facet facing +x. The handle is a C-shaped profile in the x-z plane (two arms and a bar)
// extruded across exactly that facet's width, so its side faces continue the two neighbouring
// facets' edges and the solid stays a closed 2-manifold: the handle facet is cut into three pieces
// (below, between and above the arms) and the neighbours' vertical edges are split at the arms'
// heights by the builder's T-junction snapping.
std::vector<brep::FaceInput> mugFaces(int sides, double radius_m, double height_m) {
  const Ring2 ring = facetCentredPolygon(sides, radius_m);
  const std::size_t n = ring.size();
  std::vector<brep::FaceInput> faces;
  std::vector<Eigen::Vector3d> top, bottom;
  for (const auto& q : ring) top.push_back(at(q, height_m)), bottom.push_back(at(q, 0.0));
  faces.push_back(planar(top, Eigen::Vector3d::UnitZ()));
  faces.push_back(planar(bottom, -Eigen::Vector3d::UnitZ()));
  // Arm heights (metres above the table): the handle hangs between z_a and z_d.
  const double z_a = 0.22 * height_m, z_b = z_a + 0.012, z_d = 0.84 * height_m, z_c = z_d - 0.012;
  const Eigen::Vector2d& pm = ring[n - 1];  // (x0, -w/2)
  const Eigen::Vector2d& p0 = ring[0];      // (x0, +w/2)
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Eigen::Vector2d &a = ring[i], &b = ring[i + 1];
    const Eigen::Vector2d mid = 0.5 * (a + b);
    faces.push_back(
        planar({at(a, 0), at(b, 0), at(b, height_m), at(a, height_m)}, Eigen::Vector3d(mid.x(), mid.y(), 0)));
  }
  for (const auto& [z0, z1] : {std::pair{0.0, z_a}, std::pair{z_b, z_c}, std::pair{z_d, height_m}})
    faces.push_back(planar({at(pm, z0), at(p0, z0), at(p0, z1), at(pm, z1)}, Eigen::Vector3d::UnitX()));
  const double x0 = p0.x(), y = p0.y();
  const double x1 = x0 + 0.032, bar = 0.010;  // reach of the handle and thickness of its bar
  const std::vector<Eigen::Vector2d> profile{{x0, z_a}, {x1, z_a},       {x1, z_d},       {x0, z_d},
                                             {x0, z_c}, {x1 - bar, z_c}, {x1 - bar, z_b}, {x0, z_b}};
  std::vector<Eigen::Vector3d> side_pos, side_neg;
  for (const auto& q : profile) side_pos.emplace_back(q.x(), y, q.y()), side_neg.emplace_back(q.x(), -y, q.y());
  faces.push_back(planar(side_pos, Eigen::Vector3d::UnitY()));
  faces.push_back(planar(side_neg, -Eigen::Vector3d::UnitY()));
  // The strips along the profile's edges, but not along the two attachment edges (x = x0).
  auto strip = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector3d& outward) {
    faces.push_back(planar({{a.x(), -y, a.y()}, {b.x(), -y, b.y()}, {b.x(), y, b.y()}, {a.x(), y, a.y()}}, outward));
  };
  strip(profile[0], profile[1], -Eigen::Vector3d::UnitZ());  // underside of the lower arm
  strip(profile[1], profile[2], Eigen::Vector3d::UnitX());   // back of the bar
  strip(profile[2], profile[3], Eigen::Vector3d::UnitZ());   // top of the upper arm
  strip(profile[4], profile[5], -Eigen::Vector3d::UnitZ());  // underside of the upper arm
  strip(profile[5], profile[6], -Eigen::Vector3d::UnitX());  // inside of the bar (faces the mug)
  strip(profile[6], profile[7], Eigen::Vector3d::UnitZ());   // top of the lower arm
  return faces;
}

// A bowl open at the top: a solid of revolution with a wall, tessellated into `sides` sectors. The
// outer profile goes from the foot (r, z) through `outer` to the rim, the inner one from the rim
// down through `inner` to the flat inside floor; every facet is a planar isosceles trapezoid
// between two rings, the rim an annulus (a face with a hole), foot and floor n-gons.
std::vector<brep::FaceInput> bowlFaces(int sides, const std::vector<Eigen::Vector2d>& outer,
                                       const std::vector<Eigen::Vector2d>& inner) {
  auto ringAt = [&](const Eigen::Vector2d& rz) {
    std::vector<Eigen::Vector3d> pts;
    for (const auto& q : shapes::regularPolygon(sides, rz.x())) pts.push_back(at(q, rz.y()));
    return pts;
  };
  std::vector<brep::FaceInput> faces;
  faces.push_back(planar(ringAt(outer.front()), -Eigen::Vector3d::UnitZ()));  // the foot, on the table
  auto band = [&](const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double radial_sign) {
    const auto a = ringAt(lo), b = ringAt(hi);
    const std::size_t n = a.size();
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = (i + 1) % n;
      const Eigen::Vector3d nrm = (a[j] - a[i]).cross(b[i] - a[i]).normalized();
      const Eigen::Vector3d radial(a[i].x() + a[j].x(), a[i].y() + a[j].y(), 0.0);
      faces.push_back(
          planar({a[i], a[j], b[j], b[i]}, nrm.dot(radial) * radial_sign > 0 ? nrm : Eigen::Vector3d(-nrm)));
    }
  };
  for (std::size_t k = 0; k + 1 < outer.size(); ++k)
    band(outer[k], outer[k + 1], +1.0);  // outside faces away from the axis
  brep::FaceInput rim = planar(ringAt(outer.back()), Eigen::Vector3d::UnitZ());
  rim.holes.push_back(ringAt(inner.front()));
  faces.push_back(rim);
  for (std::size_t k = 0; k + 1 < inner.size(); ++k) band(inner[k + 1], inner[k], -1.0);  // inside faces the axis
  faces.push_back(planar(ringAt(inner.back()), Eigen::Vector3d::UnitZ()));                // the floor inside
  return faces;
}

}  // namespace

brep::ObjectDatabase builtinObjects() {
  brep::ObjectDatabase o;
  o.add(finish("cube_60", "cube 60 mm, convex, symmetric, 6 faces", shapes::box({0.06, 0.06, 0.06})));
  o.add(finish("box_flat", "flat box 160 x 100 x 40 mm, convex", shapes::box({0.16, 0.10, 0.04})));
  o.add(finish("box_tall", "tall box 60 x 60 x 160 mm, convex", shapes::box({0.06, 0.06, 0.16})));
  o.add(finish("box_long", "long bar 240 x 60 x 60 mm, convex", shapes::box({0.24, 0.06, 0.06})));
  o.add(finish("panel", "standing board 200 x 40 x 180 mm, convex (occludes what is behind it)",
               shapes::box({0.20, 0.04, 0.18})));
  o.add(prismObject("l_block", "L-block, concave, asymmetric, 8 faces", Polygon2{shapes::lShape(0.14, 0.10, 0.045), {}},
                    0.06));
  o.add(prismObject("t_block", "T-block, concave, mirror-symmetric, 10 faces",
                    Polygon2{shapes::tShape(0.15, 0.12, 0.045), {}}, 0.06));
  o.add(prismObject("u_block", "U-block, concave, 10 faces", Polygon2{shapes::uShape(0.15, 0.12, 0.045), {}}, 0.08));
  o.add(
      prismObject("cross", "cross, concave, 4-fold symmetric, 14 faces", Polygon2{crossShape(0.16, 0.055), {}}, 0.05));
  o.add(extrudedProfile(
      "stairs_3", "three steps, concave, 10 faces",
      {{0, 0}, {0.15, 0}, {0.15, 0.09}, {0.10, 0.09}, {0.10, 0.06}, {0.05, 0.06}, {0.05, 0.03}, {0, 0.03}}, 0.10));
  o.add(extrudedProfile("stairs_2", "two steps, concave, 8 faces",
                        {{0, 0}, {0.12, 0}, {0.12, 0.08}, {0.06, 0.08}, {0.06, 0.04}, {0, 0.04}}, 0.12));
  o.add(prismObject("frame_square", "square frame with a through hole, faces with holes, 10 faces",
                    Polygon2{shapes::rectangle(0.16, 0.16), {reversed(shapes::rectangle(0.08, 0.08))}}, 0.045));
  o.add(prismObject(
      "frame_rect", "rectangular frame with an off-centre hole, 10 faces",
      Polygon2{shapes::rectangle(0.20, 0.13), {reversed(offsetRing(shapes::rectangle(0.10, 0.06), 0.02, 0))}}, 0.05));
  o.add(prismObject("block_slot", "block with a through slot, faces with holes, 10 faces",
                    Polygon2{shapes::rectangle(0.16, 0.10), {reversed(shapes::rectangle(0.09, 0.03))}}, 0.06));
  o.add(prismObject("tri_prism", "triangular prism, convex, 5 faces", Polygon2{shapes::regularPolygon(3, 0.08), {}},
                    0.06));
  o.add(prismObject("pent_prism", "pentagonal prism, convex, 7 faces", Polygon2{shapes::regularPolygon(5, 0.065), {}},
                    0.07));
  o.add(prismObject("hex_prism", "hexagonal prism, convex, 8 faces", Polygon2{shapes::regularPolygon(6, 0.06), {}},
                    0.08));
  o.add(prismObject("oct_prism", "octagonal prism, convex, 10 faces", Polygon2{shapes::regularPolygon(8, 0.07), {}},
                    0.06));
  o.add(prismObject("prism_12", "12-sided prism (a round part), 14 faces",
                    Polygon2{shapes::regularPolygon(12, 0.07), {}}, 0.10));
  o.add(prismObject("prism_16", "16-sided prism (a round part), 18 faces",
                    Polygon2{shapes::regularPolygon(16, 0.065), {}}, 0.12));
  o.add(prismObject("prism_28", "28-sided disc (a round part), 30 faces",
                    Polygon2{shapes::regularPolygon(28, 0.08), {}}, 0.05));
  o.add(prismObject("ring_12", "12-sided ring with a through hole, 26 faces",
                    Polygon2{shapes::regularPolygon(12, 0.085), {reversed(shapes::regularPolygon(12, 0.04))}}, 0.04));
  o.add(extrudedProfile("wedge", "wedge (ramp), convex, asymmetric, 5 faces", {{0, 0}, {0.16, 0}, {0, 0.07}}, 0.10));
  o.add(extrudedProfile("bracket", "angle bracket lying on its side, concave, 8 faces",
                        {{0, 0}, {0.14, 0}, {0.14, 0.035}, {0.04, 0.035}, {0.04, 0.10}, {0, 0.10}}, 0.09));
  o.add(prismObject("z_block", "Z-block, concave, point-symmetric, 10 faces",
                    Polygon2{{{-0.08, -0.06},
                              {0.03, -0.06},
                              {0.03, 0.015},
                              {0.08, 0.015},
                              {0.08, 0.06},
                              {-0.03, 0.06},
                              {-0.03, -0.015},
                              {-0.08, -0.015}},
                             {}},
                    0.055));
  // Curved objects, finely tessellated so the reconstruction cuts them into different patches from
  // view to view: what real cans, mugs and bowls do to the segmentation.
  o.add(finish("can", "can 66 mm x 110 mm, a 40-sided cylinder (curved), 42 faces",
               shapes::prism(Polygon2{shapes::regularPolygon(40, 0.033), {}}, 0.11), true));
  o.add(finish("mug", "mug 90 mm x 95 mm, a 32-sided cylinder with a C-shaped handle (curved, concave), 44 faces",
               mugFaces(32, 0.045, 0.095), true));
  o.add(finish(
      "bowl",
      "bowl 160 mm x 60 mm, open at the top, 32 sectors x 2 bands outside and inside (curved, concave), 131 faces",
      bowlFaces(32, {{0.040, 0.0}, {0.068, 0.028}, {0.080, 0.060}}, {{0.074, 0.060}, {0.062, 0.032}, {0.036, 0.010}}),
      true));
  return o;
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
