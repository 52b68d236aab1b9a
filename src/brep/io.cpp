// The versioned JSON format (docs/brep_format.md), PLY, OBJ and STL export.
#include "facet/brep/io.hpp"

#include <fmt/format.h>
#include <fmt/os.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <iterator>

#include "core/json_util.hpp"
#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

constexpr const char* kFormatName = "facet-brep";

std::vector<Index> loopIndices(const BRep& brep, Index loop) {
  const Loop& l = brep.loops()[static_cast<std::size_t>(loop)];
  std::vector<Index> ids;
  Index h = l.halfedge;
  for (Index k = 0; k < l.size; ++k) {
    ids.push_back(brep.halfedges()[static_cast<std::size_t>(h)].origin);
    h = brep.halfedges()[static_cast<std::size_t>(h)].next;
  }
  return ids;
}

std::vector<Index> toIndices(const nlohmann::json& j, const std::string& context) {
  if (!j.is_array()) {
    throw Error(fmt::format("{}: expected an array of vertex indices", context), ErrorCode::kInvalidFile);
  }
  std::vector<Index> ids;
  for (const auto& v : j) {
    if (!v.is_number_integer()) {
      throw Error(fmt::format("{}: vertex index is not an integer", context), ErrorCode::kInvalidFile);
    }
    ids.push_back(v.get<Index>());
  }
  return ids;
}

}  // namespace

std::string toJson(const BRep& brep) {
  nlohmann::json j;
  j["format"] = kFormatName;
  j["version"] = kJsonFormatVersion;
  j["params"] = {{"snap_tol_m", brep.params().snap_tol_m},
                 {"planarity_tol_m", brep.params().planarity_tol_m},
                 {"min_area_m2", brep.params().min_area_m2}};
  nlohmann::json vertices = nlohmann::json::array();
  for (const Vertex& v : brep.vertices()) vertices.push_back(json::fromVector3(v.position));
  j["vertices"] = std::move(vertices);
  nlohmann::json faces = nlohmann::json::array();
  for (const Face& f : brep.faces()) {
    nlohmann::json jf;
    jf["id"] = f.id;
    jf["normal"] = json::fromVector3(f.plane.normal);
    jf["offset_m"] = f.plane.offset_m;
    jf["support"] = f.support;
    jf["working_surface"] = f.working_surface;
    jf["hypothesis"] = f.hypothesis ? nlohmann::json(*f.hypothesis) : nlohmann::json(nullptr);
    jf["outer"] = loopIndices(brep, f.outer);
    nlohmann::json holes = nlohmann::json::array();
    for (Index h : f.holes) holes.push_back(loopIndices(brep, h));
    jf["holes"] = std::move(holes);
    faces.push_back(std::move(jf));
  }
  j["faces"] = std::move(faces);
  return j.dump(1);
}

namespace {

// A B-Rep JSON document read and checked for form; the builder checks the geometry.
struct Document {
  BuildParams params;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<BRep::IndexedFace> faces;
};

Document parseDocument(const std::string& text, const BuildParams& params) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for numbers like 1e9999
    throw Error(fmt::format("B-Rep JSON: not valid JSON (truncated?): {}", e.what()), ErrorCode::kInvalidFile);
  }
  const std::string ctx = "B-Rep JSON";
  const auto& format = json::field(j, "format", ctx);
  if (!format.is_string() || format.get<std::string>() != kFormatName) {
    throw Error(fmt::format("{}: 'format' must be \"{}\"", ctx, kFormatName), ErrorCode::kInvalidFile);
  }
  const auto& version = json::field(j, "version", ctx);
  if (!version.is_number_integer() || version.get<int>() != kJsonFormatVersion) {
    throw Error(fmt::format("{}: version {} is not supported (this facet reads version {})", ctx, version.dump(),
                            kJsonFormatVersion),
                ErrorCode::kInvalidFile);
  }
  Document doc{params, {}, {}};
  BuildParams& p = doc.params;
  if (auto it = j.find("params"); it != j.end() && it->is_object()) {
    p.snap_tol_m = it->value("snap_tol_m", p.snap_tol_m);
    p.planarity_tol_m = it->value("planarity_tol_m", p.planarity_tol_m);
    p.min_area_m2 = it->value("min_area_m2", p.min_area_m2);
  }
  std::vector<Eigen::Vector3d>& vertices = doc.vertices;
  const auto& jv = json::field(j, "vertices", ctx);
  if (!jv.is_array()) throw Error(fmt::format("{}: 'vertices' must be an array", ctx), ErrorCode::kInvalidFile);
  for (std::size_t i = 0; i < jv.size(); ++i)
    vertices.push_back(json::toVector3(jv[i], fmt::format("{}: vertex {}", ctx, i)));
  std::vector<BRep::IndexedFace>& faces = doc.faces;
  const auto& jfs = json::field(j, "faces", ctx);
  if (!jfs.is_array()) throw Error(fmt::format("{}: 'faces' must be an array", ctx), ErrorCode::kInvalidFile);
  for (std::size_t i = 0; i < jfs.size(); ++i) {
    const auto& jf = jfs[i];
    const std::string fctx = fmt::format("{}: face #{}", ctx, i);
    BRep::IndexedFace f;
    const auto& id = json::field(jf, "id", fctx);
    f.attributes.id = static_cast<FaceId>(json::integer(id, 0, std::numeric_limits<FaceId>::max(), fctx + ": 'id'"));
    f.attributes.plane = Plane{json::toVector3(json::field(jf, "normal", fctx), fctx + " normal"),
                               json::field(jf, "offset_m", fctx).get<double>()};
    if (auto s = jf.find("support"); s != jf.end()) {
      f.attributes.support = static_cast<std::uint64_t>(json::integer(*s, 0, INT64_MAX, fctx + ": 'support'"));
    }
    f.attributes.working_surface = jf.value("working_surface", false);
    if (auto h = jf.find("hypothesis"); h != jf.end() && !h->is_null()) {
      f.attributes.hypothesis = static_cast<std::uint32_t>(json::integer(*h, 0, UINT32_MAX, fctx + ": 'hypothesis'"));
    }
    f.outer = toIndices(json::field(jf, "outer", fctx), fctx + " outer");
    for (const auto& h : json::field(jf, "holes", fctx)) f.holes.push_back(toIndices(h, fctx + " hole"));
    faces.push_back(std::move(f));
  }
  return doc;
}

}  // namespace

BRep fromJson(const std::string& text, const BuildParams& params) {
  Document doc;
  try {
    doc = parseDocument(text, params);
  } catch (const nlohmann::json::exception& e) {  // a field of the wrong type
    throw Error(fmt::format("B-Rep JSON: {}", e.what()), ErrorCode::kInvalidFile);
  }
  // A face the builder refuses keeps the builder's code and location (kInvalidFace, kInvalidHole, ...).
  return BRep::buildIndexed(doc.vertices, doc.faces, doc.params);
}

void save(const BRep& brep, const std::filesystem::path& path) { json::writeFileAtomic(path, toJson(brep)); }

BRep load(const std::filesystem::path& path, const BuildParams& params) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open file", path.string()), ErrorCode::kInvalidFile);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    return fromJson(text, params);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", path.string(), e.what()), ErrorCode::kInvalidFile);
  } catch (const Error& e) {
    throw e.withContext(path.string());
  }
}

std::array<std::uint8_t, 3> faceColor(FaceId id) {
  // Golden-ratio hue steps keep consecutive IDs far apart in colour.
  const double hue = std::fmod(static_cast<double>(id) * 0.618033988749895, 1.0) * 6.0;
  const double s = 0.65 + 0.35 * static_cast<double>((id >> 3) % 2);
  const double v = 0.95;
  const int sector = static_cast<int>(hue);
  const double frac = hue - sector;
  const double p = v * (1 - s), q = v * (1 - s * frac), t = v * (1 - s * (1 - frac));
  double r = v, g = t, b = p;
  switch (sector) {
    case 1:
      r = q;
      g = v;
      b = p;
      break;
    case 2:
      r = p;
      g = v;
      b = t;
      break;
    case 3:
      r = p;
      g = q;
      b = v;
      break;
    case 4:
      r = t;
      g = p;
      b = v;
      break;
    case 5:
      r = v;
      g = p;
      b = q;
      break;
    default:
      break;
  }
  auto byte = [](double x) { return static_cast<std::uint8_t>(std::lround(x * 255.0)); };
  return {byte(r), byte(g), byte(b)};
}

void exportPly(const BRep& brep, const std::filesystem::path& path) {
  const TriangleMesh mesh = triangulate(brep);
  try {
    auto out = fmt::output_file(path.string());
    out.print("ply\nformat ascii 1.0\ncomment facet B-Rep, one colour per face\n");
    out.print("element vertex {}\nproperty float x\nproperty float y\nproperty float z\n", mesh.indices.size());
    out.print("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    out.print("element face {}\nproperty list uchar int vertex_indices\nproperty int face_id\nend_header\n",
              mesh.triangle_face.size());
    // Vertices are repeated per triangle so every face keeps its own colour in viewers that only
    // read vertex colours (Open3D).
    for (std::size_t t = 0; t < mesh.triangle_face.size(); ++t) {
      const auto c = faceColor(brep.faces()[static_cast<std::size_t>(mesh.triangle_face[t])].id);
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3f& p = mesh.positions[mesh.indices[3 * t + static_cast<std::size_t>(k)]];
        out.print("{} {} {} {} {} {}\n", p.x(), p.y(), p.z(), c[0], c[1], c[2]);
      }
    }
    for (std::size_t t = 0; t < mesh.triangle_face.size(); ++t) {
      out.print("3 {} {} {} {}\n", 3 * t, 3 * t + 1, 3 * t + 2,
                brep.faces()[static_cast<std::size_t>(mesh.triangle_face[t])].id);
    }
  } catch (const std::system_error& e) {
    throw Error(fmt::format("{}: cannot write PLY: {}", path.string(), e.what()), ErrorCode::kInvalidFile);
  }
}

void exportObj(const BRep& brep, const std::filesystem::path& path) {
  const TriangleMesh mesh = triangulate(brep);
  try {
    auto out = fmt::output_file(path.string());
    out.print("# facet B-Rep: {} faces, triangulated; one group per face\n", brep.faces().size());
    for (const auto& p : mesh.positions) out.print("v {} {} {}\n", p.x(), p.y(), p.z());
    Index current = kInvalid;
    for (std::size_t t = 0; t < mesh.triangle_face.size(); ++t) {
      if (mesh.triangle_face[t] != current) {
        current = mesh.triangle_face[t];
        out.print("g face_{}\n", brep.faces()[static_cast<std::size_t>(current)].id);
      }
      out.print("f {} {} {}\n", mesh.indices[3 * t] + 1, mesh.indices[3 * t + 1] + 1, mesh.indices[3 * t + 2] + 1);
    }
  } catch (const std::system_error& e) {
    throw Error(fmt::format("{}: cannot write OBJ: {}", path.string(), e.what()), ErrorCode::kInvalidFile);
  }
}

namespace {

// Little-endian, whatever the host, as the STL format says.
void appendU32(std::string& out, std::uint32_t x) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((x >> (8 * k)) & 0xFFu));
}
void appendF32(std::string& out, float x) { appendU32(out, std::bit_cast<std::uint32_t>(x)); }

}  // namespace

void exportStl(const BRep& brep, const std::filesystem::path& path) {
  const TriangleMesh mesh = triangulate(brep);
  const std::size_t count = mesh.triangle_face.size();
  if (count > std::numeric_limits<std::uint32_t>::max()) {
    throw Error(fmt::format("{}: {} triangles do not fit a binary STL", path.string(), count), ErrorCode::kInvalidFile);
  }
  // The 80-byte header must not start with "solid", which readers take for ASCII STL.
  std::string data = fmt::format("facet B-Rep, {} faces, binary STL in metres", brep.faces().size());
  data.resize(80, '\0');
  data.reserve(84 + 50 * count);
  appendU32(data, static_cast<std::uint32_t>(count));
  for (std::size_t t = 0; t < count; ++t) {
    const Eigen::Vector3d& n = brep.faces()[static_cast<std::size_t>(mesh.triangle_face[t])].plane.normal;
    for (int k = 0; k < 3; ++k) appendF32(data, static_cast<float>(n[k]));
    for (std::size_t k = 0; k < 3; ++k) {
      const Eigen::Vector3f& p = mesh.positions[mesh.indices[3 * t + k]];
      for (int c = 0; c < 3; ++c) appendF32(data, p[c]);
    }
    data.append(2, '\0');  // attribute byte count
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  out.close();
  if (!out) throw Error(fmt::format("{}: cannot write STL", path.string()), ErrorCode::kInvalidFile);
}

}  // namespace facet::brep
