#pragma once
/// @file
/// The world model of the paper, B = (F, E, V, Bd): planar faces with holes, half-edges, vertices and
/// boundary loops. A BRep is immutable once built: change it by extracting its polygons
/// (`BRep::faceInputs`), editing them and building again, so a failed edit never leaves a half-changed
/// model behind.
///
/// Frames: all coordinates are in one frame (the world frame for the world model, the camera frame
/// for a freshly reconstructed view), in metres.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace facet::brep {

/// Stable face identifier, unique within a BRep and kept across updates.
using FaceId = std::uint32_t;
/// The "no face" value (also the empty pixel in face-ID buffers).
inline constexpr FaceId kNoFace = 0xFFFFFFFFu;
/// Index into the BRep's arrays; -1 where there is none (e.g. the twin of a boundary half-edge).
using Index = std::int32_t;
inline constexpr Index kInvalid = -1;

/// Plane {p : normal · p = offset_m}; normal is unit length and points out of the solid (towards the
/// side the surface can be seen from).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_m = 0.0;

  double signedDistance(const Eigen::Vector3d& p) const { return normal.dot(p) - offset_m; }
};

struct Vertex {
  Eigen::Vector3d position;
  Index halfedge = kInvalid;  ///< one half-edge leaving this vertex
};

struct HalfEdge {
  Index origin = kInvalid;  ///< vertex the half-edge leaves
  Index twin = kInvalid;    ///< opposite half-edge in the neighbouring face; kInvalid on an open border
  Index next = kInvalid;
  Index prev = kInvalid;
  Index face = kInvalid;
  Index loop = kInvalid;
};

/// A boundary (closed loop of half-edges). Outer loops run counter-clockwise seen from the side the
/// face normal points to; hole loops run clockwise.
struct Loop {
  Index halfedge = kInvalid;  ///< first half-edge
  Index face = kInvalid;
  Index size = 0;
  bool is_hole = false;
};

struct Face {
  FaceId id = kNoFace;
  Plane plane;
  Index outer = kInvalid;    ///< index of the outer loop
  std::vector<Index> holes;  ///< indices of hole loops
  double area_m2 = 0.0;      ///< area of the outer loop minus the holes
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::uint64_t support = 0;  ///< number of measured points supporting the face
  bool working_surface = false;
  std::optional<std::uint32_t> hypothesis;  ///< object hypothesis the face belongs to, if any
};

/// Input to the builder: one planar face as 3D loops.
struct FaceInput {
  std::optional<FaceId> id;            ///< assigned by the builder when empty
  std::vector<Eigen::Vector3d> outer;  ///< ≥ 3 points; orientation fixed by the builder
  std::vector<std::vector<Eigen::Vector3d>> holes;
  std::optional<Plane> plane;  ///< fitted from the loop (Newell) when empty
  std::uint64_t support = 0;
  bool working_surface = false;
  std::optional<std::uint32_t> hypothesis;
};

struct BuildParams {
  /// Points of different faces closer than this are welded into one vertex, and a vertex closer than
  /// this to another face's edge splits that edge, so neighbouring faces share half-edge pairs.
  double snap_tol_m = 1e-4;
  /// Largest distance of a loop vertex from the face plane.
  double planarity_tol_m = 2e-3;
  /// Faces smaller than this are refused as degenerate.
  double min_area_m2 = 1e-8;
};

/// One violated invariant, naming what it concerns.
struct Violation {
  enum class Kind {
    kTwinNotMutual,
    kLoopNotClosed,
    kHoleOutsideOuter,
    kSelfIntersection,
    kVertexOffPlane,
    kZeroArea,
    kDuplicateId,
    kNonFinite,
    kTooFewVertices,
    kDuplicateEdge,
  };
  Kind kind;
  FaceId face = kNoFace;
  Index element = kInvalid;  ///< half-edge, loop or vertex index where that helps
  /// The hole, as an index into face.holes (the order of the FaceInput's holes it was built from), for
  /// the checks of a hole's own shape: kSelfIntersection and kHoleOutsideOuter. Empty otherwise
  /// (loop-level kinds name the loop in `element`).
  std::optional<std::size_t> hole;
  std::string message;  ///< for people; programs read the fields above
};

class BRep {
 public:
  BRep() = default;

  /// Builds a B-Rep from planar polygons with holes. Throws facet::Error naming the face and the
  /// problem (too few vertices, NaN, self-intersection, hole outside, non-planar, duplicate ID, ...),
  /// with a code and location to branch on:
  /// - ErrorCode::kInvalidHole, where().face and where().hole (index into FaceInput::holes): a hole
  ///   that cannot be built (too few vertices, NaN, not planar, self-intersecting, outside the outer
  ///   loop, collapsed or folded by snapping);
  /// - ErrorCode::kInvalidFace, where().face: any other problem of one face (where().face is empty for
  ///   a face without an ID);
  /// - ErrorCode::kInvalidArgument: invalid `params`, or IDs (a duplicate, where().face says which, or
  ///   the reserved kNoFace);
  /// - ErrorCode::kInvalidModel: the welded model fails validate() in a way that names no one face.
  static BRep build(const std::vector<FaceInput>& faces, const BuildParams& params = {});

  /// Like build, but a face that is refused (a bad loop), whose ID is kNoFace or already used by an
  /// earlier face, that conflicts with an earlier face (runs a shared edge the same way: overlapping
  /// surfaces) or that snapping made invalid is left out instead of failing the whole model; the IDs
  /// of the faces left out (kNoFace for a face without one), with the reason, are appended to
  /// `dropped`. Earlier faces win, so put the faces you trust first: a violation that names no face
  /// leaves out the last face. For valid `params` it never throws, and the result passes validate()
  /// and holds every input face not listed in `dropped`. Throws facet::Error only on invalid `params`
  /// (a tolerance that is negative, not finite or out of range).
  static BRep buildDroppingConflicts(const std::vector<FaceInput>& faces, const BuildParams& params,
                                     std::vector<std::pair<FaceId, std::string>>& dropped);

  /// Builds from shared vertices and loops given as vertex indices (used by the JSON reader; no
  /// snapping: half-edges pair exactly by vertex index).
  struct IndexedFace {
    FaceInput attributes;  ///< outer/holes of the attributes are ignored
    std::vector<Index> outer;
    std::vector<std::vector<Index>> holes;
  };
  static BRep buildIndexed(const std::vector<Eigen::Vector3d>& vertices, const std::vector<IndexedFace>& faces,
                           const BuildParams& params = {});

  const std::vector<Face>& faces() const { return faces_; }
  const std::vector<HalfEdge>& halfedges() const { return halfedges_; }
  const std::vector<Vertex>& vertices() const { return vertices_; }
  const std::vector<Loop>& loops() const { return loops_; }
  const BuildParams& params() const { return params_; }

  bool empty() const { return faces_.empty(); }
  std::size_t numEdges() const;  ///< undirected edges: twinned pairs count once

  /// Index of the face with this ID, or kInvalid.
  Index findFace(FaceId id) const;
  const Face& face(FaceId id) const;  ///< throws facet::Error for an unknown ID

  /// Vertex positions of a loop in order.
  std::vector<Eigen::Vector3d> loopPoints(Index loop) const;

  /// True when faces f and g share an edge (a half-edge of f has its twin in g).
  bool neighbor(FaceId f, FaceId g) const;
  /// IDs of the faces sharing an edge with f, sorted.
  std::vector<FaceId> neighbors(FaceId f) const;
  /// Face adjacency graph by face index: adjacency()[i] lists the indices of the neighbours of face i.
  const std::vector<std::vector<Index>>& adjacency() const { return adjacency_; }

  /// All faces as builder input (the loops as stored, IDs and attributes kept).
  std::vector<FaceInput> faceInputs() const;

  /// Every violated invariant; empty when the B-Rep is valid.
  std::vector<Violation> validate() const;

  /// The same B-Rep moved rigidly: p' = T * p.
  BRep transformed(const Eigen::Isometry3d& T) const;

  /// Smallest ID not used by any face (for adding faces).
  FaceId nextId() const;

  /// Identifies this content: every build or transform gets a new number, copies keep it. Lets
  /// consumers (the projector) reuse what they derived from a model they have seen before.
  std::uint64_t revision() const { return revision_; }

 private:
  friend struct BRepAccess;
  friend struct BRepTestAccess;  // defined only by tests, to break invariants on purpose
  void finish();                 // derived values: area, centroid, ID index, adjacency
  std::vector<Vertex> vertices_;
  std::vector<HalfEdge> halfedges_;
  std::vector<Loop> loops_;
  std::vector<Face> faces_;
  std::vector<std::vector<Index>> adjacency_;
  std::vector<std::pair<FaceId, Index>> id_index_;  ///< sorted by ID
  BuildParams params_;
  std::uint64_t revision_ = 0;  // 0: the empty B-Rep
};

/// Human-readable name of a violation kind ("twin-not-mutual", ...).
const char* toString(Violation::Kind kind);

}  // namespace facet::brep
