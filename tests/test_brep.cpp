// B-Rep core: construction, topology of closed solids, every invariant and every bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "facet/brep/brep.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {

// Test seam declared in brep.hpp: lets tests break a built B-Rep on purpose.
struct BRepTestAccess {
  static std::vector<HalfEdge>& halfedges(BRep& b) { return b.halfedges_; }
  static std::vector<Vertex>& vertices(BRep& b) { return b.vertices_; }
  static std::vector<Face>& faces(BRep& b) { return b.faces_; }
  static std::vector<Loop>& loops(BRep& b) { return b.loops_; }
};

namespace {

using shapes::TableObject;

bool hasKind(const std::vector<Violation>& v, Violation::Kind kind) {
  return std::any_of(v.begin(), v.end(), [&](const Violation& x) { return x.kind == kind; });
}

long eulerLhs(const BRep& b) {
  // V - E + F - H = 2 (S - G): rings (holes) enter as in the Euler–Poincaré formula.
  long holes = 0;
  for (const auto& f : b.faces()) holes += static_cast<long>(f.holes.size());
  return static_cast<long>(b.vertices().size()) - static_cast<long>(b.numEdges()) +
         static_cast<long>(b.faces().size()) - holes;
}

bool allTwinned(const BRep& b) {
  return std::all_of(b.halfedges().begin(), b.halfedges().end(), [](const HalfEdge& h) { return h.twin != kInvalid; });
}

FaceInput square(double s, double z = 0.0) {
  FaceInput f;
  f.outer = {{0, 0, z}, {s, 0, z}, {s, s, z}, {0, s, z}};
  return f;
}

TEST(BRepClosed, BoxHasTwinsAndEulerTwo) {
  const BRep b = BRep::build(shapes::box({0.2, 0.3, 0.4}));
  EXPECT_TRUE(b.validate().empty());
  EXPECT_EQ(b.faces().size(), 6u);
  EXPECT_EQ(b.vertices().size(), 8u);
  EXPECT_EQ(b.numEdges(), 12u);
  EXPECT_TRUE(allTwinned(b));
  EXPECT_EQ(eulerLhs(b), 2);
  for (const auto& f : b.faces()) EXPECT_EQ(b.neighbors(f.id).size(), 4u);
  double total = 0;
  for (const auto& f : b.faces()) total += f.area_m2;
  EXPECT_NEAR(total, 2 * (0.2 * 0.3 + 0.2 * 0.4 + 0.3 * 0.4), 1e-12);
}

TEST(BRepClosed, LPrismHasTwinsAndEulerTwo) {
  const BRep b = BRep::build(shapes::prism(Polygon2{shapes::lShape(0.3, 0.2, 0.05), {}}, 0.1));
  EXPECT_TRUE(b.validate().empty());
  EXPECT_EQ(b.faces().size(), 8u);
  EXPECT_EQ(b.vertices().size(), 12u);
  EXPECT_EQ(b.numEdges(), 18u);
  EXPECT_TRUE(allTwinned(b));
  EXPECT_EQ(eulerLhs(b), 2);
}

TEST(BRepClosed, FrameWithHoleHasTwinsAndGenusOne) {
  const Polygon2 frame{shapes::rectangle(0.2, 0.2), {shapes::rectangle(0.1, 0.1)}};
  const BRep b = BRep::build(shapes::prism(frame, 0.05));
  EXPECT_TRUE(b.validate().empty());
  EXPECT_EQ(b.faces().size(), 10u);
  EXPECT_EQ(b.vertices().size(), 16u);
  EXPECT_EQ(b.numEdges(), 24u);
  EXPECT_TRUE(allTwinned(b));
  EXPECT_EQ(eulerLhs(b), 0);  // one through hole: 2 (1 - 1)
  EXPECT_NEAR(b.faces()[0].area_m2, 0.04 - 0.01, 1e-12);
  EXPECT_EQ(b.faces()[0].holes.size(), 1u);
}

TEST(BRepClosed, PrismWithManySidesIsClosed) {
  const BRep b = BRep::build(shapes::prism(Polygon2{shapes::regularPolygon(24, 0.05), {}}, 0.1));
  EXPECT_TRUE(b.validate().empty());
  EXPECT_EQ(b.faces().size(), 26u);
  EXPECT_TRUE(allTwinned(b));
  EXPECT_EQ(eulerLhs(b), 2);
}

TEST(BRepNeighbors, TableSceneObjectsNeighbourTheTable) {
  const auto objects = shapes::sampleObjects();
  const BRep b = BRep::build(shapes::tableScene(1.2, 0.8, objects));
  ASSERT_TRUE(b.validate().empty()) << b.validate().front().message;
  const Face& table = b.faces().front();
  EXPECT_TRUE(table.working_surface);
  EXPECT_EQ(table.holes.size(), objects.size());
  // Every wall stands on the table or on the island inside the frame.
  std::size_t walls_on_table = 0;
  for (const auto& f : b.faces()) {
    if (std::abs(f.plane.normal.z()) < 1e-9 && b.neighbor(f.id, table.id)) ++walls_on_table;
  }
  EXPECT_EQ(walls_on_table, 4u + 4u + 4u + 6u + 4u);
  // Only the table's outer border stays open.
  std::size_t open = 0;
  for (const auto& h : b.halfedges()) open += h.twin == kInvalid ? 1 : 0;
  EXPECT_EQ(open, 4u);
  EXPECT_FALSE(b.neighbor(b.faces()[1].id, b.faces()[1].id));
}

TEST(BRepBuild, SnapsNearCoincidentCornersAndSplitsTJunctions) {
  // Two squares side by side, the right one's shared edge offset by 30 µm and split in two:
  // the left square's long edge must be split so all three pieces find twins.
  FaceInput left = square(0.1);
  FaceInput right;
  right.outer = {{0.10003, 0, 0}, {0.2, 0, 0}, {0.2, 0.1, 0}, {0.10003, 0.1, 0}, {0.10002, 0.05, 0}};
  const BRep b = BRep::build({left, right}, BuildParams{.snap_tol_m = 1e-4});
  ASSERT_TRUE(b.validate().empty());
  EXPECT_TRUE(b.neighbor(b.faces()[0].id, b.faces()[1].id));
  std::size_t twinned = 0;
  for (const auto& h : b.halfedges()) twinned += h.twin != kInvalid ? 1 : 0;
  EXPECT_EQ(twinned, 4u);
  // Without snapping they stay apart.
  const BRep apart = BRep::build({left, right}, BuildParams{.snap_tol_m = 1e-6});
  EXPECT_FALSE(apart.neighbor(apart.faces()[0].id, apart.faces()[1].id));
}

TEST(BRepBuild, AssignsStableIdsAndKeepsGivenOnes) {
  FaceInput a = square(0.1);
  a.id = 7;
  FaceInput b = square(0.1, 0.5);
  const BRep m = BRep::build({a, b});
  EXPECT_EQ(m.faces()[0].id, 7u);
  EXPECT_EQ(m.faces()[1].id, 8u);
  EXPECT_EQ(m.nextId(), 9u);
  EXPECT_EQ(m.findFace(7), 0);
  EXPECT_EQ(m.findFace(3), kInvalid);
  EXPECT_THROW((void)m.face(3), Error);
}

TEST(BRepBuild, OrientsLoopsAboutTheNormal) {
  FaceInput f = square(0.1);
  std::reverse(f.outer.begin(), f.outer.end());
  f.plane = Plane{Eigen::Vector3d::UnitZ(), 0.0};
  const BRep b = BRep::build({f});
  const FacePolygon fp = facePolygon(b, 0);
  EXPECT_GT(signedArea(fp.polygon.outer), 0);
  EXPECT_NEAR(b.faces()[0].centroid.x(), 0.05, 1e-12);
}

// buildDroppingConflicts keeps its contract on IDs build() refuses: the later face leaves, not the model.
TEST(BRepBuildDropping, TakenOrReservedIdsDropTheLaterFace) {
  FaceInput a = square(0.1);
  FaceInput b = square(0.1, 1.0);
  FaceInput c = square(0.1, 2.0);
  FaceInput d = square(0.1, 3.0);
  a.id = 3;
  b.id = 3;        // taken by a
  c.id = kNoFace;  // reserved
  std::vector<std::pair<FaceId, std::string>> dropped;
  const BRep m = BRep::buildDroppingConflicts({a, b, c, d}, {}, dropped);
  EXPECT_TRUE(m.validate().empty());
  ASSERT_EQ(m.faces().size(), 2u);
  EXPECT_NEAR(m.face(3).centroid.z(), 0.0, 1e-12);  // the earlier face won
  EXPECT_NEAR(m.face(4).centroid.z(), 3.0, 1e-12);  // d numbered after the largest kept ID
  ASSERT_EQ(dropped.size(), 2u);
  EXPECT_EQ(dropped[0].first, 3u);
  EXPECT_NE(dropped[0].second.find("used by an earlier face"), std::string::npos) << dropped[0].second;
  EXPECT_EQ(dropped[1].first, kNoFace);
  EXPECT_NE(dropped[1].second.find("reserved"), std::string::npos) << dropped[1].second;
}

TEST(BRepBuildDropping, NoIdLeftDropsTheFaceWithout) {
  FaceInput a = square(0.1);
  FaceInput b = square(0.1, 1.0);
  a.id = kNoFace - 1;
  EXPECT_THROW((void)BRep::build({a, b}), Error);  // would have numbered b kNoFace
  std::vector<std::pair<FaceId, std::string>> dropped;
  const BRep m = BRep::buildDroppingConflicts({a, b}, {}, dropped);
  EXPECT_TRUE(m.validate().empty());
  ASSERT_EQ(m.faces().size(), 1u);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].first, kNoFace);
}

TEST(BRepBuildDropping, InvalidParamsStillThrow) {
  BuildParams p;
  p.snap_tol_m = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<FaceId, std::string>> dropped;
  EXPECT_THROW((void)BRep::buildDroppingConflicts({square(0.1)}, p, dropped), Error);
}

TEST(BRepTransform, MovesVerticesPlanesAndCentroids) {
  const BRep b = BRep::build(shapes::box({0.1, 0.1, 0.1}));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, -0.2, 1.0);
  const BRep moved = b.transformed(T);
  EXPECT_TRUE(moved.validate().empty());
  for (std::size_t f = 0; f < b.faces().size(); ++f) {
    EXPECT_TRUE(moved.faces()[f].centroid.isApprox(T * b.faces()[f].centroid, 1e-12));
    EXPECT_NEAR(moved.faces()[f].area_m2, b.faces()[f].area_m2, 1e-12);
  }
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  EXPECT_THROW((void)b.transformed(scaled), Error);
}

// --- Bad input: every case is refused with the face named, and nothing is returned. ---

void expectRefused(const std::vector<FaceInput>& faces, const std::string& fragment) {
  try {
    (void)BRep::build(faces);
    FAIL() << "accepted a bad input; expected an error containing: " << fragment;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(BRepBadInput, FewerThanThreeVertices) {
  FaceInput f;
  f.id = 4;
  f.outer = {{0, 0, 0}, {1, 0, 0}};
  expectRefused({f}, "face 4 (input #0): outer loop has 2 distinct vertices");
  FaceInput dup = square(0.1);
  dup.outer = {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  expectRefused({dup}, "2 distinct vertices");
  EXPECT_NO_THROW((void)BRep::build({square(0.1)}));
}

TEST(BRepBadInput, NaNAndInfCoordinates) {
  FaceInput f = square(0.1);
  f.outer[2].y() = std::numeric_limits<double>::quiet_NaN();
  expectRefused({f}, "NaN, infinite or out-of-range");
  f.outer[2].y() = std::numeric_limits<double>::infinity();
  expectRefused({f}, "NaN, infinite or out-of-range");
  FaceInput h = square(1.0);
  h.holes = {{{0.2, 0.2, 0}, {0.4, 0.2, 0}, {0.4, std::nan(""), 0}}};
  expectRefused({h}, "hole 0 has a NaN");
}

TEST(BRepBadInput, SelfIntersectingLoop) {
  FaceInput bow;
  bow.id = 2;
  bow.plane = Plane{Eigen::Vector3d::UnitZ(), 0};
  bow.outer = {{0, 0, 0}, {1, 1, 0}, {1, 0, 0}, {0, 1, 0}};
  expectRefused({bow}, "face 2 (input #0): outer loop intersects itself");
  FaceInput hole = square(1.0);
  hole.holes = {{{0.2, 0.2, 0}, {0.4, 0.4, 0}, {0.4, 0.2, 0}, {0.2, 0.4, 0}}};
  expectRefused({hole}, "hole 0 intersects itself");
}

TEST(BRepBadInput, HoleOutsideOuterLoop) {
  FaceInput f = square(1.0);
  f.holes = {{{0.8, 0.8, 0}, {1.2, 0.8, 0}, {1.2, 1.2, 0}, {0.8, 1.2, 0}}};
  expectRefused({f}, "hole 0 lies (partly) outside the outer loop");
  f.holes = {{{0.2, 0.2, 0}, {0.4, 0.2, 0}, {0.4, 0.4, 0}, {0.2, 0.4, 0}}};
  EXPECT_NO_THROW((void)BRep::build({f}));
}

TEST(BRepBadInput, NonPlanarLoop) {
  FaceInput f = square(1.0);
  f.outer[2].z() = 0.05;
  expectRefused({f}, "is not planar");
  f.outer[2].z() = 0.0005;  // within 2 mm: accepted
  EXPECT_NO_THROW((void)BRep::build({f}));
}

TEST(BRepBadInput, DuplicateIds) {
  FaceInput a = square(0.1);
  FaceInput b = square(0.1, 1.0);
  a.id = 3;
  b.id = 3;
  expectRefused({a, b}, "face ID 3 is used by more than one face");
}

TEST(BRepBadInput, ZeroAreaFace) {
  FaceInput f;
  f.outer = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  expectRefused({f}, "degenerate");
}

TEST(BRepBadInput, OppositeNormalsOnSharedEdge) {
  FaceInput a = square(0.1);
  FaceInput b;
  b.outer = {{0.1, 0, 0}, {0.2, 0, 0}, {0.2, 0.1, 0}, {0.1, 0.1, 0}};
  b.plane = Plane{-Eigen::Vector3d::UnitZ(), 0.0};
  a.plane = Plane{Eigen::Vector3d::UnitZ(), 0.0};
  // Flipped normal on b: the shared edge runs the same way in both faces.
  expectRefused({a, b}, "same direction");
}

// --- validate(): each invariant is found on a broken model and absent on the good one. ---

class BrokenBox : public ::testing::Test {
 protected:
  BRep good = BRep::build(shapes::box({0.1, 0.1, 0.1}));
  BRep bad = good;
  void SetUp() override { ASSERT_TRUE(good.validate().empty()); }
};

TEST_F(BrokenBox, TwinNotMutual) {
  auto& he = BRepTestAccess::halfedges(bad);
  he[0].twin = he[1].twin;
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kTwinNotMutual));
}

TEST_F(BrokenBox, LoopNotClosed) {
  auto& he = BRepTestAccess::halfedges(bad);
  he[2].next = he[0].next;
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kLoopNotClosed));
}

TEST_F(BrokenBox, VertexOffPlane) {
  BRepTestAccess::vertices(bad)[0].position.z() += 0.01;
  const auto v = bad.validate();
  ASSERT_TRUE(hasKind(v, Violation::Kind::kVertexOffPlane));
}

TEST_F(BrokenBox, NonFiniteVertex) {
  BRepTestAccess::vertices(bad)[3].position.x() = std::nan("");
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kNonFinite));
}

TEST_F(BrokenBox, DuplicateIds) {
  BRepTestAccess::faces(bad)[1].id = BRepTestAccess::faces(bad)[0].id;
  const auto v = bad.validate();
  ASSERT_TRUE(hasKind(v, Violation::Kind::kDuplicateId));
  EXPECT_NE(v.front().message.find("used by more than one face"), std::string::npos);
}

TEST_F(BrokenBox, ZeroArea) {
  // Collapse the top face onto a line by moving two of its vertices onto the other two.
  auto& verts = BRepTestAccess::vertices(bad);
  const auto pts = bad.loopPoints(bad.faces()[0].outer);
  for (auto& v : verts) {
    if (v.position.isApprox(pts[2])) v.position = pts[1];
    if (v.position.isApprox(pts[3])) v.position = pts[0];
  }
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kZeroArea));
}

TEST_F(BrokenBox, SelfIntersection) {
  // Swap two vertices of the top face's outer loop: a bow tie.
  auto& verts = BRepTestAccess::vertices(bad);
  const auto& loop = bad.loops()[static_cast<std::size_t>(bad.faces()[0].outer)];
  const Index h0 = loop.halfedge;
  const Index h1 = bad.halfedges()[static_cast<std::size_t>(h0)].next;
  std::swap(verts[static_cast<std::size_t>(bad.halfedges()[static_cast<std::size_t>(h0)].origin)].position,
            verts[static_cast<std::size_t>(bad.halfedges()[static_cast<std::size_t>(h1)].origin)].position);
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kSelfIntersection));
}

TEST_F(BrokenBox, TooFewVertices) {
  BRepTestAccess::loops(bad)[0].size = 2;
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kTooFewVertices));
}

TEST(BRepValidate, HoleOutsideOuter) {
  FaceInput f = square(1.0);
  f.holes = {{{0.2, 0.2, 0}, {0.4, 0.2, 0}, {0.4, 0.4, 0}, {0.2, 0.4, 0}}};
  BRep good = BRep::build({f});
  ASSERT_TRUE(good.validate().empty());
  BRep bad = good;
  for (auto& v : BRepTestAccess::vertices(bad)) {
    if (v.position.x() == 0.4) v.position.x() = 1.4;
  }
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kHoleOutsideOuter));
}

TEST(BRepValidate, DuplicateEdge) {
  BRep good = BRep::build({square(1.0)});
  BRep bad = good;
  // Make the loop a→b→a→... by pointing a vertex at another: two half-edges become equal.
  auto& he = BRepTestAccess::halfedges(bad);
  he[2].origin = he[0].origin;
  he[3].origin = he[1].origin;
  EXPECT_TRUE(hasKind(bad.validate(), Violation::Kind::kDuplicateEdge));
}

// --- Errors a program can read: the code and the face or hole, besides the message. ---

Error buildError(const std::vector<FaceInput>& faces, const BuildParams& params = {}) {
  try {
    (void)BRep::build(faces, params);
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "accepted a bad input";
  return Error("accepted");
}

FaceInput squareWithHoles(FaceId id, std::vector<std::vector<Eigen::Vector3d>> holes) {
  FaceInput f = square(1.0);
  f.id = id;
  f.holes = std::move(holes);
  return f;
}

const std::vector<Eigen::Vector3d> kGoodHole = {{0.1, 0.1, 0}, {0.2, 0.1, 0}, {0.2, 0.2, 0}, {0.1, 0.2, 0}};

TEST(BRepErrorCodes, SelfIntersectingHoleNamesTheFaceAndTheHole) {
  const std::vector<Eigen::Vector3d> bow = {{0.5, 0.5, 0}, {0.7, 0.7, 0}, {0.7, 0.5, 0}, {0.5, 0.7, 0}};
  const Error e = buildError({square(0.1, 5.0), squareWithHoles(7, {kGoodHole, bow})});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidHole) << e.what();
  EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(7));
  EXPECT_EQ(e.where().hole, std::optional<std::size_t>(1));
  EXPECT_STREQ(e.what(), "face 7 (input #1): hole 1 intersects itself");
}

TEST(BRepErrorCodes, EveryHoleProblemIsAHoleError) {
  const std::vector<Eigen::Vector3d> outside = {{0.8, 0.8, 0}, {1.2, 0.8, 0}, {1.2, 1.2, 0}, {0.8, 1.2, 0}};
  const std::vector<Eigen::Vector3d> two = {{0.5, 0.5, 0}, {0.6, 0.5, 0}};
  const std::vector<Eigen::Vector3d> off_plane = {{0.5, 0.5, 0}, {0.6, 0.5, 0}, {0.6, 0.6, 0.05}};
  // Distinct points closer than the snap tolerance: welding leaves one vertex.
  const std::vector<Eigen::Vector3d> speck = {{0.5, 0.5, 0}, {0.50003, 0.5, 0}, {0.50003, 0.50003, 0}};
  for (const auto& hole : {outside, two, off_plane, speck}) {
    const std::vector<Eigen::Vector3d> good2 = {{0.1, 0.3, 0}, {0.2, 0.3, 0}, {0.2, 0.4, 0}, {0.1, 0.4, 0}};
    const Error e = buildError({squareWithHoles(3, {kGoodHole, good2, hole})});
    EXPECT_EQ(e.code(), ErrorCode::kInvalidHole) << e.what();
    EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(3)) << e.what();
    EXPECT_EQ(e.where().hole, std::optional<std::size_t>(2)) << e.what();
    EXPECT_NE(std::string(e.what()).find("hole 2"), std::string::npos) << e.what();
  }
}

TEST(BRepErrorCodes, HoleFoldedByWeldingIsAHoleError) {
  // A sliver of a hole whose thin end a vertex of another face, within the snap tolerance of both its
  // sides, splits: on its own the hole is fine, welded it crosses itself.
  FaceInput wall;
  wall.id = 1;
  wall.outer = {{0.68, 0.49997, 0}, {0.68, 0.2, 0}, {0.68, 0.2, 0.3}, {0.68, 0.49997, 0.3}};
  const FaceInput floor = squareWithHoles(2, {kGoodHole, {{0.5, 0.5, 0}, {0.7, 0.5, 0}, {0.5, 0.5004, 0}}});
  EXPECT_NO_THROW((void)BRep::build({floor}));
  const Error e = buildError({wall, floor});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidHole) << e.what();
  EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(2));
  EXPECT_EQ(e.where().hole, std::optional<std::size_t>(1));
  EXPECT_STREQ(e.what(), "face 2: hole 1 intersects itself (after welding shared vertices and splitting T-junctions)");
}

TEST(BRepErrorCodes, OuterLoopProblemsAreFaceErrors) {
  FaceInput two;
  two.id = 4;
  two.outer = {{0, 0, 0}, {1, 0, 0}};
  Error e = buildError({square(0.1, 5.0), two});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidFace) << e.what();
  EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(4));
  EXPECT_FALSE(e.where().hole);
  EXPECT_STREQ(e.what(), "face 4 (input #1): outer loop has 2 distinct vertices, at least 3 needed");
  // Without an ID the face can only be named by its input index, in the message.
  two.id.reset();
  e = buildError({two});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidFace);
  EXPECT_FALSE(e.where().face);
}

TEST(BRepErrorCodes, OppositeNormalsOnASharedEdgeNameTheLaterFace) {
  FaceInput a = square(0.1);
  a.id = 1;
  a.plane = Plane{Eigen::Vector3d::UnitZ(), 0.0};
  FaceInput b;
  b.id = 2;
  b.outer = {{0.1, 0, 0}, {0.2, 0, 0}, {0.2, 0.1, 0}, {0.1, 0.1, 0}};
  b.plane = Plane{-Eigen::Vector3d::UnitZ(), 0.0};
  const Error e = buildError({a, b});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidFace) << e.what();
  EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(2));
}

TEST(BRepErrorCodes, DuplicateIdIsAnArgumentErrorNamingTheId) {
  FaceInput a = square(0.1);
  FaceInput b = square(0.1, 1.0);
  a.id = 3;
  b.id = 3;
  const Error e = buildError({a, b});
  EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
  EXPECT_EQ(e.where().face, std::optional<std::uint32_t>(3));
  EXPECT_FALSE(e.where().hole);
}

TEST(BRepErrorCodes, BadParamsAreArgumentErrors) {
  BuildParams p;
  p.planarity_tol_m = -1.0;
  const Error e = buildError({square(0.1)}, p);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
  EXPECT_FALSE(e.where().face);
}

TEST(BRepErrorCodes, ValidateNamesTheHole) {
  BRep good =
      BRep::build({squareWithHoles(5, {kGoodHole, {{0.5, 0.5, 0}, {0.7, 0.5, 0}, {0.7, 0.7, 0}, {0.5, 0.7, 0}}})});
  ASSERT_TRUE(good.validate().empty());
  BRep bad = good;
  for (auto& v : BRepTestAccess::vertices(bad)) {
    if (v.position.x() == 0.7) v.position.x() = 1.7;  // the second hole pokes out of the outer loop
  }
  const std::vector<Violation> violations = bad.validate();
  const auto it = std::find_if(violations.begin(), violations.end(),
                               [](const Violation& v) { return v.kind == Violation::Kind::kHoleOutsideOuter; });
  ASSERT_NE(it, violations.end());
  EXPECT_EQ(it->face, 5u);
  EXPECT_EQ(it->hole, std::optional<std::size_t>(1));
  // Violations of the outer loop name no hole.
  for (const Violation& v : violations) {
    if (v.kind != Violation::Kind::kHoleOutsideOuter && v.kind != Violation::Kind::kSelfIntersection) {
      EXPECT_FALSE(v.hole) << v.message;
    }
  }
}

TEST(BRepErrorCodes, NamesAreStable) {
  EXPECT_EQ(errorCodeName(ErrorCode::kInvalidArgument), "invalid-argument");
  EXPECT_EQ(errorCodeName(ErrorCode::kInvalidFile), "invalid-file");
  EXPECT_EQ(errorCodeName(ErrorCode::kInvalidFace), "invalid-face");
  EXPECT_EQ(errorCodeName(ErrorCode::kInvalidHole), "invalid-hole");
  EXPECT_EQ(errorCodeName(ErrorCode::kInvalidModel), "invalid-model");
  EXPECT_EQ(errorCodeName(ErrorCode::kBackend), "backend");
  EXPECT_EQ(errorCodeName(ErrorCode::kDiverged), "diverged");
  EXPECT_EQ(errorCodeName(ErrorCode::kRefused), "refused");
}

TEST(BRepErrorCodes, FileProblemsAreFileErrors) {
  try {
    (void)load("/nonexistent/facet_brep.json");
    FAIL() << "loaded a missing file";
  } catch (const Error& err) {
    EXPECT_EQ(err.code(), ErrorCode::kInvalidFile) << err.what();
  }
  for (const char* text : {"{\"format\": \"facet-brep\"", "{\"format\": \"other\", \"version\": 1}", "[1, 2]",
                           "{\"format\": \"facet-brep\", \"version\": 1}"}) {
    try {
      (void)fromJson(text);
      FAIL() << "read " << text;
    } catch (const Error& err) {
      EXPECT_EQ(err.code(), ErrorCode::kInvalidFile) << text << ": " << err.what();
    }
  }
  // A well-formed file whose face the builder refuses keeps the builder's code and location.
  FaceInput f = square(0.1);
  f.id = 9;
  std::string text = toJson(BRep::build({f}));
  const auto at = text.find("\"outer\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find(']', at) - at + 1, "\"outer\": [0, 1]");
  try {
    (void)fromJson(text);
    FAIL() << "read a face of two vertices";
  } catch (const Error& err) {
    EXPECT_EQ(err.code(), ErrorCode::kInvalidFace) << err.what();
    EXPECT_EQ(err.where().face, std::optional<std::uint32_t>(9));
  }
}

}  // namespace
}  // namespace facet::brep
