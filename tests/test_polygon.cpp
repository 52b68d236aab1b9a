// Face geometry in the plane: booleans with holes (Clipper), the overlap area, and triangulation (GLU).
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"

namespace facet::brep {
namespace {

Ring2 translated(Ring2 r, double dx, double dy) {
  for (auto& q : r) q += Eigen::Vector2d(dx, dy);
  return r;
}

Ring2 cw(Ring2 r) {
  std::reverse(r.begin(), r.end());
  return r;
}

TEST(Polygon, AreaCentroidContainsWithHoles) {
  const Polygon2 frame{shapes::rectangle(2, 2), {cw(shapes::rectangle(1, 1))}};
  EXPECT_DOUBLE_EQ(area(frame), 3.0);
  EXPECT_TRUE(centroid(frame).isZero(1e-12));
  EXPECT_TRUE(contains(frame, {0.8, 0.0}));
  EXPECT_FALSE(contains(frame, {0.0, 0.0}));  // in the hole
  EXPECT_TRUE(contains(frame, {0.5, 0.0}));   // on the hole's border
  EXPECT_FALSE(contains(frame, {1.5, 0.0}));
  const Polygon2 off{translated(shapes::rectangle(2, 2), 1, 0), {cw(translated(shapes::rectangle(1, 1), 1.5, 0))}};
  // Square area 4 centred at (1,0) minus 1 at (1.5,0): centroid x = (4*1 - 1*1.5) / 3.
  EXPECT_NEAR(centroid(off).x(), (4.0 - 1.5) / 3.0, 1e-12);
}

TEST(Polygon, SelfIntersection) {
  EXPECT_FALSE(selfIntersects(shapes::lShape(1, 1, 0.2)));
  EXPECT_TRUE(selfIntersects({{0, 0}, {1, 1}, {1, 0}, {0, 1}}));
  EXPECT_TRUE(selfIntersects({{0, 0}, {2, 0}, {1, 0}, {1, 1}}));  // folds back on itself
}

TEST(PolygonBoolean, UnionFillsAHoleAndMergesOverlaps) {
  const Polygon2 table{shapes::rectangle(2, 2), {cw(shapes::rectangle(0.5, 0.5))}};
  const Polygon2 patch{shapes::rectangle(0.6, 0.6), {}};
  const auto closed = unite({table, patch});
  ASSERT_EQ(closed.size(), 1u);
  EXPECT_TRUE(closed[0].holes.empty());  // the hole closes, as when an object leaves
  EXPECT_NEAR(area(closed[0]), 4.0, 1e-9);

  const Polygon2 a{shapes::rectangle(1, 1), {}};
  const Polygon2 b{translated(shapes::rectangle(1, 1), 0.5, 0), {}};
  EXPECT_NEAR(totalArea(unite({a, b})), 1.5, 1e-9);
  EXPECT_NEAR(totalArea(intersect(a, b)), 0.5, 1e-9);
  EXPECT_NEAR(totalArea(subtract(a, b)), 0.5, 1e-9);
  const Polygon2 far{translated(shapes::rectangle(1, 1), 5, 0), {}};
  EXPECT_EQ(unite({a, far}).size(), 2u);
  EXPECT_TRUE(intersect(a, far).empty());
}

TEST(PolygonBoolean, IntersectionAndDifferenceKeepHoles) {
  const Polygon2 frame{shapes::rectangle(2, 2), {cw(shapes::rectangle(1, 1))}};
  const Polygon2 strip{shapes::rectangle(3, 0.2), {}};
  // The strip crosses the frame twice around its hole: two pieces of 0.5 × 0.2.
  const auto inter = intersect(frame, strip);
  EXPECT_EQ(inter.size(), 2u);
  EXPECT_NEAR(totalArea(inter), 0.2, 1e-9);
  const Polygon2 big{shapes::rectangle(4, 4), {}};
  const auto diff = subtract(big, frame);
  // 16 - 3: the outer ring with a hole plus the island left in the frame's hole.
  EXPECT_NEAR(totalArea(diff), 13.0, 1e-9);
  EXPECT_EQ(diff.size(), 2u);
  std::size_t with_hole = 0;
  for (const auto& p : diff) with_hole += p.holes.size();
  EXPECT_EQ(with_hole, 1u);
}

// The allocation-free overlap against Clipper's intersection: shared borders (the same polygon, a
// square beside another, a hole's rim), holes on either side, either ring orientation, and random
// star polygons with holes moved over each other.
TEST(PolygonBoolean, IntersectionAreaAgreesWithClipper) {
  const Polygon2 frame{shapes::rectangle(2, 2), {cw(shapes::rectangle(1, 1))}};
  const Polygon2 square{shapes::rectangle(1, 1), {}};
  const Polygon2 beside{translated(shapes::rectangle(1, 1), 1, 0), {}};
  EXPECT_NEAR(intersectionArea(frame, frame), 3.0, 1e-12);
  EXPECT_NEAR(intersectionArea(square, square), 1.0, 1e-12);
  EXPECT_NEAR(intersectionArea(square, beside), 0.0, 1e-12);  // one shared edge, opposite sides
  EXPECT_NEAR(intersectionArea(frame, square), 0.0, 1e-12);   // the square fills the frame's hole
  EXPECT_NEAR(intersectionArea(Polygon2{shapes::rectangle(2, 2), {}}, frame), 3.0, 1e-12);  // rims shared
  EXPECT_NEAR(intersectionArea(Polygon2{cw(shapes::rectangle(1, 1)), {}}, beside), 0.0, 1e-12);
  EXPECT_NEAR(intersectionArea(Polygon2{cw(shapes::rectangle(2, 2)), {}}, square), 1.0, 1e-12);  // clockwise outer
  const Polygon2 strip{shapes::rectangle(3, 0.2), {}};
  EXPECT_NEAR(intersectionArea(frame, strip), 0.2, 1e-12);
  EXPECT_NEAR(intersectionArea(strip, frame), 0.2, 1e-12);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> radius(0.3, 1.0), shift(-0.8, 0.8);
  const auto star = [&](int n) {
    Ring2 r;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * std::numbers::pi * i / n, rr = radius(rng);
      r.emplace_back(rr * std::cos(a), rr * std::sin(a));
    }
    return r;
  };
  for (int trial = 0; trial < 200; ++trial) {
    const Polygon2 a{star(5 + trial % 17), {cw(shapes::regularPolygon(6, 0.15))}};
    const Polygon2 b{translated(star(4 + trial % 11), shift(rng), shift(rng)),
                     {cw(translated(shapes::regularPolygon(5, 0.08), 0.03, 0.0))}};
    const double clipper = totalArea(intersect(a, b));
    EXPECT_NEAR(intersectionArea(a, b), clipper, 1e-5) << "trial " << trial;
    EXPECT_NEAR(intersectionArea(b, a), clipper, 1e-5) << "trial " << trial;
  }
}

TEST(PolygonBoolean, GrowMovesEveryBorderOutwardAndShrinkClosesNarrowParts) {
  // A 1 x 1 square grown by 0.1: 1.2 x 1.2 (mitred corners stay square).
  const auto grown = grow(Polygon2{shapes::rectangle(1, 1), {}}, 0.1);
  ASSERT_EQ(grown.size(), 1u);
  EXPECT_NEAR(area(grown[0]), 1.44, 1e-6);
  // A 2 x 2 frame with a 1 x 1 hole: the outer border moves out, the hole's border in.
  const Polygon2 frame{shapes::rectangle(2, 2), {cw(shapes::rectangle(1, 1))}};
  const auto thicker = grow(frame, 0.1);
  ASSERT_EQ(thicker.size(), 1u);
  ASSERT_EQ(thicker[0].holes.size(), 1u);
  EXPECT_NEAR(area(thicker[0]), 2.2 * 2.2 - 0.8 * 0.8, 1e-6);
  // Grown by more than half the hole's width, the hole closes.
  const auto filled = grow(frame, 0.6);
  ASSERT_EQ(filled.size(), 1u);
  EXPECT_TRUE(filled[0].holes.empty());
  // A 3 x 0.2 strip shrunk by 0.15 is gone.
  EXPECT_TRUE(grow(Polygon2{shapes::rectangle(3, 0.2), {}}, -0.15).empty());
}

double triangleArea(const Triangulation& t) {
  double sum = 0;
  for (const auto& tri : t.triangles) {
    sum += signedArea({t.points[tri[0]], t.points[tri[1]], t.points[tri[2]]});
  }
  return sum;
}

TEST(Triangulation, AreasSumToFaceAreaWithHoles) {
  const Polygon2 frame{shapes::rectangle(2, 2), {cw(shapes::rectangle(1, 1))}};
  const Triangulation t = triangulate(frame);
  EXPECT_EQ(t.triangles.size(), 8u);
  EXPECT_NEAR(triangleArea(t), area(frame), 1e-12);

  Polygon2 swiss{shapes::rectangle(1, 1), {}};
  for (int i = 0; i < 3; ++i)
    swiss.holes.push_back(cw(translated(shapes::regularPolygon(7, 0.08), -0.3 + 0.3 * i, 0.1)));
  const Triangulation ts = triangulate(swiss);
  EXPECT_NEAR(triangleArea(ts), area(swiss), 1e-12);
  for (const auto& tri : ts.triangles) {
    EXPECT_GT(signedArea({ts.points[tri[0]], ts.points[tri[1]], ts.points[tri[2]]}), 0);  // counter-clockwise
  }
}

TEST(Triangulation, ConcaveShapesAndRandomStarPolygons) {
  for (const Ring2& ring : {shapes::lShape(1, 1, 0.2), shapes::tShape(1, 1, 0.2), shapes::uShape(1, 1, 0.2)}) {
    const Polygon2 p{ring, {}};
    EXPECT_NEAR(triangleArea(triangulate(p)), area(p), 1e-12);
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> radius(0.3, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Ring2 star;
    const int n = 5 + trial;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * std::numbers::pi * i / n;
      const double r = radius(rng);
      star.emplace_back(r * std::cos(a), r * std::sin(a));
    }
    const Polygon2 p{star, {cw(shapes::regularPolygon(6, 0.1))}};
    EXPECT_NEAR(triangleArea(triangulate(p)), area(p), 1e-12) << "trial " << trial;
  }
}

TEST(Triangulation, MeshOfABRepCoversEveryFace) {
  const BRep b = BRep::build(shapes::tableScene(1.2, 0.8, shapes::sampleObjects()));
  const TriangleMesh mesh = triangulate(b);
  std::vector<double> per_face(b.faces().size(), 0.0);
  for (std::size_t t = 0; t < mesh.triangle_face.size(); ++t) {
    const Eigen::Vector3d p0 = mesh.positions[mesh.indices[3 * t]].cast<double>();
    const Eigen::Vector3d p1 = mesh.positions[mesh.indices[3 * t + 1]].cast<double>();
    const Eigen::Vector3d p2 = mesh.positions[mesh.indices[3 * t + 2]].cast<double>();
    const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    const auto f = static_cast<std::size_t>(mesh.triangle_face[t]);
    per_face[f] += 0.5 * n.norm();
    EXPECT_GT(n.dot(b.faces()[f].plane.normal), 0) << "triangle " << t << " faces away from its face's normal";
  }
  for (std::size_t f = 0; f < b.faces().size(); ++f) EXPECT_NEAR(per_face[f], b.faces()[f].area_m2, 1e-6);
}

}  // namespace
}  // namespace facet::brep
