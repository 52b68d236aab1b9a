#pragma once
// Internal to src/recog: the indexed models, the scene as the search reads it, and the placed-model
// geometry (association, refinement, verification) that recognizer.cpp drives.
#include "facet/brep/geometry.hpp"
#include "facet/recog/recognizer.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

namespace facet::recog::detail {

// The rotation taking the orthonormal frame of (a0, a1) onto that of (b0, b1): a0 exactly onto b0.
inline Eigen::Matrix3d frameRotation(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1, const Eigen::Vector3d& b0,
                                     const Eigen::Vector3d& b1) {
  auto frame = [](const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
    Eigen::Matrix3d F;
    const Eigen::Vector3d e0 = x.normalized();
    const Eigen::Vector3d e2 = x.cross(y).normalized();
    F << e0, e2.cross(e0), e2;
    return F;
  };
  return frame(b0, b1) * frame(a0, a1).transpose();
}

// A model face in the model frame, with its polygon in its own plane frame (for containment).
struct ModelFace {
  brep::FaceId id = brep::kNoFace;
  brep::Plane plane;
  double area_m2 = 0.0;
  double diameter_m = 0.0;  // largest distance between two of its vertices
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  bool bottom = false;        // in z = 0 facing −z: the face the model rests on
  brep::FacePolygon polygon;  // model frame
  // Per ring of `polygon` (outer, then holes), per vertex: the sine of the border's turn there, 1 at
  // a right angle or sharper.
  std::vector<std::vector<double>> turn_sin;
  std::vector<Eigen::Vector3d> outer;  // outer loop vertices, model frame
  // A tessellated curved surface: the neighbouring faces within twice normal_angle_max_rad of this
  // one (indices into Model::faces), over which one reconstructed patch runs on, their area with
  // its own, and per ring and edge (from vertex k - 1 to k) whether the surface goes on smoothly
  // across it (an edge shared with one of them). Empty and the face's own area for a polyhedron.
  std::vector<int> smooth;
  double span_area_m2 = 0.0;
  std::vector<std::vector<char>> smooth_edge;
};

// Two neighbouring, non-parallel faces of a model (one per orbit of its symmetry group).
struct ModelPair {
  int a = 0, b = 0;    // indices into Model::faces
  double angle = 0.0;  // between the normals, radians
  int convexity = 0;   // bit 0: b behind a's plane; bit 1: a behind b's plane
};

// An upward face of a model (parallel to the bottom) and one of its outer edges, for seeds from one
// horizontal scene face on the table (one per orbit).
struct TopEdge {
  int face = 0;
  Eigen::Vector3d p0, p1;  // model frame, in the face's counter-clockwise order
};

struct Model {
  const brep::ObjectModel* model = nullptr;
  std::vector<ModelFace> faces;
  std::vector<ModelPair> pairs;
  std::vector<TopEdge> top_edges;
  std::vector<Eigen::Isometry3d> symmetries;
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();  // vertex centroid
  double radius_m = 0.0;                                // of the vertices about the reference
  double visible_area_m2 = 0.0;                         // non-bottom faces
  std::vector<Eigen::Vector3d> vertices;                // model frame
  std::vector<Eigen::Vector3d> bottom_points;           // vertices in z = 0
  brep::TriangleMesh mesh;                              // model frame, for inside tests
  std::vector<Eigen::Vector3d> footprint;               // bottom samples more than inside_tol from its border
  // Samples of the non-bottom faces (≤ ~60 per face) with their outward normals: where a view must
  // see the placed model's surface (the see-through check).
  std::vector<Eigen::Vector3d> surface_points, surface_normals;
  Eigen::AlignedBox3d box;  // model frame
  // A curved body that is no surface of revolution (a mug: its handle): a point of the body's axis
  // (model z through it), about which the search turns a verified placement to see whether the scene
  // decides its turn.
  std::optional<Eigen::Vector3d> spin_point;
  // Its surface samples (4 mm grid) beyond the body's radius about that axis, with their outward
  // normals: where the view's depth decides its turn.
  std::vector<Eigen::Vector3d> turn_points, turn_normals;
};

Model indexModel(const brep::ObjectModel& model, const RecognizerParams& params);

// A scene face as the search reads it (world frame).
struct SceneFace {
  brep::FaceId id = brep::kNoFace;
  brep::Plane plane;
  double area_m2 = 0.0;
  double diameter_m = 0.0;
  double radius_m = 0.0;  // of its outer vertices about the centroid
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> outer;               // outer loop, world frame
  std::vector<std::vector<Eigen::Vector3d>> holes;  // world frame
  std::vector<Eigen::Vector3d> points;              // boundary points for the fits (≤ ~96)
  // Per point of `points`, where the view's measured depth is at hand (sceneOf): whether the view
  // lost the face there rather than reaching its edge. It measured the face just inside the point
  // and, just beyond it, a surface clearly in front of the face's plane (an occluding object) or
  // nothing of its grid (the image's edge). Empty without the depth.
  std::vector<char> cut;
  std::vector<Eigen::Vector3d> samples;  // interior grid, for free-space checks
  bool table = false;
};

// Where the working surface was measured: its face rasterised in its plane (5 mm cells).
struct TableRaster {
  brep::PlaneFrame frame;
  Eigen::Vector2d min = Eigen::Vector2d::Zero();
  double cell_m = 0.005;
  int width = 0, height = 0;
  std::vector<std::uint8_t> measured;
  bool at(const Eigen::Vector3d& p) const;
};

struct Scene {
  std::vector<SceneFace> faces;
  TableRaster table_raster;  // empty without a working-surface face
  std::optional<brep::Plane> table;
};

// Where the view's measured depth is at hand (withDepth), each face's `cut` border points are marked.
Scene sceneOf(const brep::BRep& brep, const std::optional<brep::Plane>& table, const ViewEvidence* view);

// Scene face s assigned to model face m (indices).
struct Match {
  int model_face = 0;
  int scene_face = 0;
};

// A placed model and what it explains.
struct Candidate {
  const Model* model = nullptr;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // T_world_model
  std::vector<Match> matches;
  double quick_area_m2 = 0.0;  // scene area assigned (each capped by its model face's area)
  int faces = 0;               // model faces with a match (the bottom on the table counts)
  Score score;
  std::vector<brep::FaceId> explained;
  // Passed every check but coverage, with at least kBlockerShare of the coverage needed: too little
  // of it is seen to name it, but it competes in the set, so that a smaller wrong model that fits the
  // same faces is not named in its place.
  bool blocker = false;
  double weight = 0.0;  // what it adds to a set: explained scene area less contradicted evidence
  // A kept hypothesis that competes with the view's new candidates (Recognizer::follow): its id and
  // the views that saw it; 0 for a new candidate.
  std::uint32_t kept_id = 0;
  int kept_views = 0;
};

inline constexpr double kBlockerShare = 0.8;

// Assigns scene faces to the placed model's faces (normals, plane distance, overlap in the plane);
// `loose` widens the tolerances (for refinement from a rough seed).
void associate(Candidate& c, const Scene& scene, const RecognizerParams& params, bool loose,
               const std::vector<char>* claimed = nullptr);
// Gauss-Newton over the matches: scene points onto model planes, points outside their model face
// back inside it (none where the view lost the face, SceneFace::cut), and the bottom onto the table
// when upright. Re-associates between iterations.
// Iterations [first, last) (the search's are [0, 8), its polish [8, 8 + kPolishIterations)): the
// first three associate loosely (a rough seed). Stops early once a step turns the model by less
// than kSettledRotation_rad and moves it by less than kSettledTranslation_m.
void refine(Candidate& c, const Scene& scene, const RecognizerParams& params, const std::vector<char>* claimed,
            int first = 0, int last = 8);
inline constexpr double kSettledRotation_rad = 1e-4, kSettledTranslation_m = 1e-5;  // 0.006°, 0.01 mm
inline constexpr int kPolishIterations = 16;
// Whether the current view is at hand (φ(C) to look placed models up in).
inline bool withView(const ViewEvidence* view) { return view != nullptr && view->current != nullptr; }
// Whether the view's measured depth is at hand: one value per pixel of its camera's grid.
inline bool withDepth(const ViewEvidence* view) {
  return view != nullptr &&
         view->measured_depth.size() == static_cast<std::size_t>(view->camera.width) * view->camera.height;
}
// The least coverage any candidate can be accepted with: min_coverage_seen where a view could
// confirm it, else min_coverage.
inline double lowestCoverage(const RecognizerParams& params, const ViewEvidence* view) {
  return withView(view) ? std::min(params.min_coverage, params.min_coverage_seen) : params.min_coverage;
}

// What a placed model needs in coverage beyond the thresholds where it does not rest upright on the
// table (c.score.on_table, set by verify): the table is one of the planes that fix its pose.
inline double offTableCoverage(const Candidate& c) { return c.score.on_table ? 0.0 : 0.1; }
// The full check; fills c.score and c.explained and returns whether the candidate is accepted (sets
// c.blocker where only its coverage falls short). `accepted_before`: a kept hypothesis, which an
// earlier view accepted; that acceptance stands for this view's confirmation (min_coverage_seen
// suffices) unless this view contradicts it.
bool verify(Candidate& c, const Scene& scene, const RecognizerParams& params, const ViewEvidence* view,
            bool accepted_before = false);
// The share of the placed model's camera-facing samples that the view saw through (-1 where φ(C) does
// not fit the camera); sets c.score.seen_samples to those it measured where the model puts them.
double seeThrough(Candidate& c, const RecognizerParams& params, const ViewEvidence& view);
// Where the view's measured depth is at hand (withDepth): over the placed model's camera-facing turn
// samples (Model::turn_points), those measured within tol of it, each weighing 1 - (d / tol)² (d the
// measured depth's distance behind it), less those seen through by more than tol; 0 without it.
double depthSupport(const Candidate& c, const RecognizerParams& params, const ViewEvidence& view, double tol);

// The nearest point of a polygon's rings to q, and whether q lies on the polygon (even-odd over all
// rings), in one pass over the edges: refinement asks both for every border point.
struct BorderHit {
  Eigen::Vector2d nearest;
  double d2 = std::numeric_limits<double>::infinity();
  bool inside = false;
  // The nearest edge: in ring `ring` (0 the outer, k hole k - 1; -1 none), from vertex `edge` - 1
  // (cyclic) to `edge`, with `nearest` at `t` (0..1) along it.
  int ring = -1;
  std::size_t edge = 0;
  double t = 0.0;
};
BorderHit nearestBorder(const brep::Polygon2& polygon, const Eigen::Vector2d& q);

// The best consistent subset of one conflict group (`group` sorted by weight, heaviest first;
// conflict[a][b] for indices into v): exact by branch and bound up to exact_max hypotheses, a greedy
// choice improved by single swaps beyond.
std::vector<std::size_t> chooseIn(const std::vector<std::size_t>& group, const std::vector<Candidate>& v,
                                  const std::vector<std::vector<char>>& conflict, std::size_t exact_max);

// A curved body that is no surface of revolution (Model::spin_point): its turns (turn.cpp).
inline constexpr int kSpinSteps = 16;  // turns of a verified placement that the search tries
// Two placements of a model whose weights lie within this share are undecided between (below).
inline constexpr double kUndecidedShare = 0.9;
// T turned by `angle` about the line through p along axis (world frame).
Eigen::Isometry3d turned(const Eigen::Isometry3d& T, const Eigen::Vector3d& p, const Eigen::Vector3d& axis,
                         double angle);
// `after` (refined from `before`) turned back to before's turn about the model's axis: refinement
// sees only the body, the same at every turn, and would let a turn the view's depth decided drift.
Eigen::Isometry3d keepTurn(const Model& m, const Eigen::Isometry3d& before, const Eigen::Isometry3d& after);
// Two placements of one model that the scene does not decide between: within kUndecidedShare of
// each other's weight, at poses no symmetry of the model maps onto each other (1 cm, 6°).
bool undecidedPoses(const Model& m, double wa, const Eigen::Isometry3d& Ta, double wb, const Eigen::Isometry3d& Tb);
struct TurnChoice {
  std::size_t best = 0;                                  // index into the turns
  Eigen::Isometry3d at = Eigen::Isometry3d::Identity();  // its pose at the angle the depth supports best
  bool undecided = false;
};
// Of a spun placement's verified turns (weights set), the one to keep. Where the view's depth was
// measured, a turn whose handle it supports (depthSupport at its best angle within its step) by
// kTurnMargin less than the best turn's is ruled out: the handle is where the camera measured it,
// not where it saw through. Of those left, the heaviest; undecided where another left is an
// undecidedPoses pair with it; decided, of the turns within kUndecidedShare of its weight (one
// turn), the one the depth supports most.
TurnChoice chooseTurn(const std::vector<Candidate>& turns, const RecognizerParams& params, const ViewEvidence* view);

// The same placed solid (T times one of the model's symmetries) with its +z nearest the table normal:
// a cube on any of its sides rests upright.
Eigen::Isometry3d mostUpright(const Model& m, const Eigen::Isometry3d& T, const brep::Plane& table);
// Whether the placed model, resting upright (model +z along the table normal).
bool upright(const Eigen::Isometry3d& T, const brep::Plane& table, double angle_rad);
// Points of `b` (its vertices) deeper than tol inside the placed solid `a`.
int pointsInside(const Model& a, const Eigen::Isometry3d& T_world_a, const std::vector<Eigen::Vector3d>& world_points,
                 double tol);

}  // namespace facet::recog::detail

namespace facet::recog {

struct Recognizer::Index {
  brep::ObjectDatabase database;  // a copy: the models point into it
  std::vector<detail::Model> models;
};

}  // namespace facet::recog
