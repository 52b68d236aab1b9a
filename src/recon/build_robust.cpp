// The robust build: the B-Rep built from the faces, and each face or hole that the builder or
// validate() refuses given up and counted, until the rest builds and validates.
#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <utility>
#include <vector>

#include "facet/core/error.hpp"
#include "recon/internal.hpp"

namespace facet::recon::internal {
namespace {

// Which face, or which hole of a face, an error of the builder or a violation of validate() concerns.
struct Defect {
  brep::FaceId face = brep::kNoFace;
  std::optional<std::size_t> hole;  // a bad hole costs the hole, not the face
};

// Empty where the error names no single face of the input (bad parameters, a duplicate ID, ...).
std::optional<Defect> defectOf(const Error& e) {
  const bool face_level = e.code() == ErrorCode::kInvalidFace || e.code() == ErrorCode::kInvalidHole;
  if (!face_level || !e.where().face) return std::nullopt;
  return Defect{*e.where().face, e.code() == ErrorCode::kInvalidHole ? e.where().hole : std::nullopt};
}

// Empty where the violation names no face (a vertex) or two (a duplicate ID).
std::optional<Defect> defectOf(const brep::Violation& v) {
  if (v.face == brep::kNoFace || v.kind == brep::Violation::Kind::kDuplicateId) return std::nullopt;
  return Defect{v.face, v.hole};
}

// Gives up the holes and faces named in `defects`, counting them; false, with nothing given up, when
// one of them is not known.
bool dropDefects(const std::vector<std::optional<Defect>>& defects, BuiltFaces& built, int& dropped, int& repaired) {
  std::vector<brep::FaceId> bad;
  std::vector<std::pair<brep::FaceId, std::size_t>> holes;
  for (const std::optional<Defect>& d : defects) {
    if (!d) return false;
    if (d->hole) {
      holes.emplace_back(d->face, *d->hole);
    } else {
      bad.push_back(d->face);
    }
  }
  std::sort(holes.begin(), holes.end());
  holes.erase(std::unique(holes.begin(), holes.end()), holes.end());
  for (auto it = holes.rbegin(); it != holes.rend(); ++it) {
    for (auto& f : built.faces) {
      if (*f.id == it->first && it->second < f.holes.size()) {
        f.holes.erase(f.holes.begin() + static_cast<std::ptrdiff_t>(it->second));
        ++repaired;
      }
    }
  }
  std::size_t w = 0;
  for (std::size_t k = 0; k < built.faces.size(); ++k) {
    if (std::find(bad.begin(), bad.end(), *built.faces[k].id) != bad.end()) {
      ++dropped;
      continue;
    }
    if (w != k) {
      built.faces[w] = std::move(built.faces[k]);
      built.segment[w] = built.segment[k];
    }
    ++w;
  }
  built.faces.resize(w);
  built.segment.resize(w);
  return true;
}

// Each try gives up at least one hole or face; a view never has this many bad ones.
constexpr int kBuildAttemptsMax = 64;

}  // namespace

// Builds the B-Rep; a face that the builder or validate() refuses is dropped and counted, so one bad
// face never costs the whole view. Decides on the error's code and location, never on its message.
brep::BRep buildRobust(BuiltFaces& built, const brep::BuildParams& bp, bool validate, int& dropped, int& repaired) {
  for (int attempt = 0; attempt < kBuildAttemptsMax; ++attempt) {
    brep::BRep b;
    try {
      b = brep::BRep::build(built.faces, bp);
    } catch (const Error& e) {
      if (!dropDefects({defectOf(e)}, built, dropped, repaired)) throw;
      continue;
    }
    if (!validate) return b;
    const std::vector<brep::Violation> violations = b.validate();
    if (violations.empty()) return b;
    std::vector<std::optional<Defect>> defects;
    for (const brep::Violation& v : violations) defects.push_back(defectOf(v));
    if (!dropDefects(defects, built, dropped, repaired)) {
      const brep::Violation& v = violations.front();
      ErrorLocation where;
      if (v.face != brep::kNoFace) where.face = v.face;
      where.hole = v.hole;
      throw Error(fmt::format("reconstruction: invalid B-Rep: {}", v.message), ErrorCode::kInvalidModel, where);
    }
  }
  throw Error(
      fmt::format("reconstruction: could not build a valid B-Rep after dropping faces {} times", kBuildAttemptsMax),
      ErrorCode::kDiverged);
}

}  // namespace facet::recon::internal
