#pragma once
// Internal helpers for JSON files: reading with errors that name the file and field, Eigen values.
// Every error they throw is about a file or a JSON text, so it carries ErrorCode::kInvalidFile at the
// source: a reader that calls them need not rewrap it.
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <span>
#include <string>

namespace facet::json {

/// Parses a whole file; throws facet::Error naming the file on a missing file or a syntax error.
nlohmann::json readFile(const std::filesystem::path& path);
/// Parses a document held in memory; throws facet::Error (kInvalidFile) naming `context` on a syntax error.
nlohmann::json parseText(const std::string& text, const std::string& context);
/// Writes text to path through a temporary file and a rename, so readers never see half a file.
void writeFileAtomic(const std::filesystem::path& path, const std::string& text);

/// The member `key` of `j`, or an error "<context>: missing field 'key'".
const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& context);

/// Refuses a `j` that is not an object, or that has a member not among `keys`:
/// "<context>: unknown key 'k' (known: a, b, ...)".
void expectKeys(const nlohmann::json& j, std::span<const char* const> keys, const std::string& context);
inline void expectKeys(const nlohmann::json& j, std::initializer_list<const char*> keys, const std::string& context) {
  expectKeys(j, std::span<const char* const>(keys.begin(), keys.size()), context);
}

/// The member `key` of the object `j`, or `fallback` where it has none; a member of another type is an
/// error "<context>: 'key' must be a number" (or "true or false").
double numberOr(const nlohmann::json& j, const char* key, double fallback, const std::string& context);
bool booleanOr(const nlohmann::json& j, const char* key, bool fallback, const std::string& context);
/// numberOr, and the value must be finite and in [lo, hi] (lo itself refused where `open_lo`): else an
/// error "<context>: 'key' is v, outside [lo, hi]" (kInvalidFile).
double numberIn(const nlohmann::json& j, const char* key, double fallback, double lo, double hi, bool open_lo,
                const std::string& context);

/// An integer in [lo, hi]; a float, a string or a number out of range is an error naming `what`
/// (nlohmann's get<int> on 1e300 would be undefined behaviour).
std::int64_t integer(const nlohmann::json& v, std::int64_t lo, std::int64_t hi, const std::string& what);

Eigen::Vector3d toVector3(const nlohmann::json& j, const std::string& context);
nlohmann::json fromVector3(const Eigen::Vector3d& v);
/// A pose as a 4 × 4 row-major array of arrays (metres); checks it is rigid.
Eigen::Isometry3d toPose(const nlohmann::json& j, const std::string& context);
nlohmann::json fromPose(const Eigen::Isometry3d& T);
/// A pose as the nested 4 × 4 form or a flat row-major list of 16 (the calibration files accept both);
/// checks it is rigid and re-orthonormalises the rotation that 17 printed digits leave.
Eigen::Isometry3d poseFromJson(const nlohmann::json& a, const std::string& where);

}  // namespace facet::json
