// Triangulation of faces with holes through GLU's tessellator (libglu1-mesa): it handles holes,
// collinear points and touching rings without a GL context, so we do not write ear clipping.
#include "facet/brep/geometry.hpp"

#include <GL/glu.h>

#include <array>
#include <vector>

#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

struct TessState {
  Triangulation* out = nullptr;
  std::vector<std::array<GLdouble, 3>> coords;  // reserved before the first vertex: stable addresses for GLU
  std::array<std::uint32_t, 3> pending{};
  std::size_t pending_count = 0;
  bool failed = false;
};

void GLAPIENTRY onBegin(GLenum /*type*/, void* /*data*/) {}
void GLAPIENTRY onEdgeFlag(GLboolean /*flag*/, void* /*data*/) {}  // forces GL_TRIANGLES output
void GLAPIENTRY onVertex(void* vertex, void* data) {
  auto* state = static_cast<TessState*>(data);
  state->pending[state->pending_count++] = static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(vertex));
  if (state->pending_count == 3) {
    state->out->triangles.push_back(state->pending);
    state->pending_count = 0;
  }
}
void GLAPIENTRY onCombine(GLdouble coords[3], void* /*vertex_data*/[4], GLfloat /*weight*/[4], void** out, void* data) {
  auto* state = static_cast<TessState*>(data);
  state->out->points.emplace_back(coords[0], coords[1]);
  *out = reinterpret_cast<void*>(static_cast<std::uintptr_t>(state->out->points.size() - 1));
}
void GLAPIENTRY onError(GLenum /*error*/, void* data) { static_cast<TessState*>(data)->failed = true; }

template <typename F>
_GLUfuncptr callback(F* f) {
  return reinterpret_cast<_GLUfuncptr>(f);
}

}  // namespace

namespace {

// Strictly convex rings without holes (most faces of boxes and prisms) need no tessellator.
bool strictlyConvex(const Ring2& ring) {
  const std::size_t n = ring.size();
  if (n < 3) return false;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring[(i + 1) % n] - ring[i];
    const Eigen::Vector2d b = ring[(i + 2) % n] - ring[(i + 1) % n];
    if (a.x() * b.y() - a.y() * b.x() <= 1e-12 * a.norm() * b.norm()) return false;
  }
  return true;
}

}  // namespace

Triangulation triangulate(const Polygon2& polygon) {
  Triangulation result;
  triangulate(polygon, result);
  return result;
}

void triangulate(const Polygon2& polygon, Triangulation& result) {
  result.points.clear();
  result.triangles.clear();
  if (polygon.holes.empty() && strictlyConvex(polygon.outer)) {
    result.points.assign(polygon.outer.begin(), polygon.outer.end());
    for (std::uint32_t i = 1; i + 1 < polygon.outer.size(); ++i) result.triangles.push_back({0, i, i + 1});
    return;
  }
  // The coordinates GLU reads are kept per thread, so repeated calls reuse their buffer.
  thread_local std::vector<std::array<GLdouble, 3>> coords;
  std::size_t vertices = polygon.outer.size();
  for (const auto& hole : polygon.holes) vertices += hole.size();
  coords.clear();
  coords.reserve(vertices);
  TessState state;
  state.out = &result;
  state.coords.swap(coords);
  struct GiveBack {  // the buffer goes back to the thread's scratch on every path out
    TessState& state;
    ~GiveBack() { coords.swap(state.coords); }
  } give_back{state};
  GLUtesselator* tess = gluNewTess();
  if (tess == nullptr) throw Error("triangulate: gluNewTess failed (out of memory)");
  gluTessCallback(tess, GLU_TESS_BEGIN_DATA, callback(&onBegin));
  gluTessCallback(tess, GLU_TESS_EDGE_FLAG_DATA, callback(&onEdgeFlag));
  gluTessCallback(tess, GLU_TESS_VERTEX_DATA, callback(&onVertex));
  gluTessCallback(tess, GLU_TESS_COMBINE_DATA, callback(&onCombine));
  gluTessCallback(tess, GLU_TESS_ERROR_DATA, callback(&onError));
  gluTessProperty(tess, GLU_TESS_WINDING_RULE, GLU_TESS_WINDING_ODD);
  gluTessNormal(tess, 0.0, 0.0, 1.0);

  gluTessBeginPolygon(tess, &state);
  auto addRing = [&](const Ring2& ring) {
    gluTessBeginContour(tess);
    for (const auto& q : ring) {
      result.points.push_back(q);
      state.coords.push_back({q.x(), q.y(), 0.0});
      gluTessVertex(tess, state.coords.back().data(),
                    reinterpret_cast<void*>(static_cast<std::uintptr_t>(result.points.size() - 1)));
    }
    gluTessEndContour(tess);
  };
  addRing(polygon.outer);
  for (const auto& hole : polygon.holes) addRing(hole);
  gluTessEndPolygon(tess);
  gluDeleteTess(tess);
  if (state.failed) throw Error("triangulate: the GLU tessellator rejected the polygon");
}

TriangleMesh triangulate(const BRep& brep) {
  TriangleMesh mesh;
  for (std::size_t f = 0; f < brep.faces().size(); ++f) {
    const FacePolygon fp = facePolygon(brep, static_cast<Index>(f));
    const Triangulation t = triangulate(fp.polygon);
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    for (const auto& q : t.points) mesh.positions.push_back(fp.frame.toWorld(q).cast<float>());
    for (const auto& tri : t.triangles) {
      for (std::uint32_t i : tri) mesh.indices.push_back(base + i);
      mesh.triangle_face.push_back(static_cast<Index>(f));
    }
  }
  return mesh;
}

}  // namespace facet::brep
