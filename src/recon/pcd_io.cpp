// PCD reading and writing. Reading is strict and our own (header checked line by line, sizes checked
// against the file, body decoded with bounds checks); writing goes through PCL. The only translation
// unit of the library that includes PCL.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "facet/core/error.hpp"
#include "facet/recon/io.hpp"

namespace facet::recon {
namespace {

// Largest cloud facet reads: 16 M points (a 4096 x 4096 organized cloud, or an unorganized one of one row).
constexpr long kMaxWidth = 1L << 24;
constexpr long kMaxHeight = 1L << 16;
constexpr long kMaxPoints = 1L << 24;

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> size, count;
  std::vector<char> type;
  long width = -1, height = -1, points = -1;
  std::string data;
  std::size_t data_offset = 0;
};

PcdHeader readHeader(const std::filesystem::path& path, std::ifstream& in) {
  PcdHeader h;
  std::string line;
  bool any = false;
  // Stricter than PCL, which crashes on some headers it half accepts (an empty first line, say): every
  // line is a comment or one known key, each key once, no blank lines.
  std::vector<std::string> seen;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty() && line[0] == '#') continue;
    if (line.empty() || std::isspace(static_cast<unsigned char>(line[0])) != 0 ||
        line.find('\0') != std::string::npos) {
      throw Error(fmt::format("{}: not a PCD file (blank, indented or binary line in the header)", path.string()),
                  ErrorCode::kInvalidFile);
    }
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
      throw Error(fmt::format("{}: PCD header line {} appears twice", path.string(), key), ErrorCode::kInvalidFile);
    }
    seen.push_back(key);
    auto ints = [&](std::vector<int>& out) {
      int x;
      while (ss >> x) out.push_back(x);
    };
    if (key == "VERSION") {
      std::string version;
      if (!(ss >> version)) {
        throw Error(fmt::format("{}: PCD VERSION line without a version", path.string()), ErrorCode::kInvalidFile);
      }
    } else if (key == "VIEWPOINT") {
      double v[7];
      for (double& x : v) {
        if (!(ss >> x)) {
          throw Error(fmt::format("{}: PCD VIEWPOINT needs 7 numbers", path.string()), ErrorCode::kInvalidFile);
        }
      }
    } else if (key == "FIELDS") {
      std::string f;
      while (ss >> f) h.fields.push_back(f);
    } else if (key == "SIZE") {
      ints(h.size);
    } else if (key == "COUNT") {
      ints(h.count);
    } else if (key == "TYPE") {
      std::string t;
      while (ss >> t) h.type.push_back(t.empty() ? '?' : t[0]);
    } else if (key == "WIDTH") {
      if (!(ss >> h.width)) {
        throw Error(fmt::format("{}: PCD WIDTH is not a number", path.string()), ErrorCode::kInvalidFile);
      }
    } else if (key == "HEIGHT") {
      if (!(ss >> h.height)) {
        throw Error(fmt::format("{}: PCD HEIGHT is not a number", path.string()), ErrorCode::kInvalidFile);
      }
    } else if (key == "POINTS") {
      if (!(ss >> h.points)) {
        throw Error(fmt::format("{}: PCD POINTS is not a number", path.string()), ErrorCode::kInvalidFile);
      }
    } else if (key == "DATA") {
      ss >> h.data;
      h.data_offset = static_cast<std::size_t>(in.tellg());
      // PCL 1.13 goes on reading comment and header lines after DATA (and then sizes its buffers from
      // them): data that starts like one is refused rather than misread.
      char next[9] = {0};
      in.read(next, sizeof next);
      const std::string start(next, static_cast<std::size_t>(in.gcount()));
      for (const char* k :
           {"#", "VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"}) {
        if (start.rfind(k, 0) == 0) {
          throw Error(fmt::format("{}: PCD data starts with '{}', which PCL would read as another header line",
                                  path.string(), k),
                      ErrorCode::kInvalidFile);
        }
      }
      in.clear();
      break;
    } else {
      throw Error(fmt::format("{}: not a PCD file (unexpected header line '{}')", path.string(), line.substr(0, 40)),
                  ErrorCode::kInvalidFile);
    }
    any = true;
  }
  if (!any || h.data.empty()) {
    throw Error(fmt::format("{}: not a PCD file (no DATA line in the header)", path.string()), ErrorCode::kInvalidFile);
  }
  return h;
}

// LZF (liblzf's format, which PCD's binary_compressed uses), bounds-checked. Returns the bytes written,
// or a value other than out.size() on corrupt input.
std::size_t lzfDecompress(const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out) {
  std::size_t ip = 0, op = 0;
  const std::size_t n = in.size(), m = out.size();
  while (ip < n) {
    const std::size_t ctrl = in[ip++];
    if (ctrl < 32) {  // a run of ctrl + 1 literal bytes
      const std::size_t len = ctrl + 1;
      if (ip + len > n || op + len > m) return 0;
      std::memcpy(out.data() + op, in.data() + ip, len);
      ip += len;
      op += len;
      continue;
    }
    std::size_t len = ctrl >> 5;  // a back reference
    if (ip >= n) return 0;
    if (len == 7) {
      len += in[ip++];
      if (ip >= n) return 0;
    }
    const std::size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
    len += 2;
    if (back > op || op + len > m) return 0;
    for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
  }
  return op;
}

// The header's fields, sizes, types and counts agree, and the cloud's size is within what facet
// reads; returns the count of each field (1 where the header has no COUNT line).
std::vector<int> checkedCounts(const PcdHeader& h, const std::string& name) {
  if (h.fields.empty() || h.size.size() != h.fields.size() || h.type.size() != h.fields.size()) {
    throw Error(fmt::format("{}: PCD header is inconsistent ({} fields, {} sizes, {} types)", name, h.fields.size(),
                            h.size.size(), h.type.size()),
                ErrorCode::kInvalidFile);
  }
  std::vector<int> count = h.count.empty() ? std::vector<int>(h.fields.size(), 1) : h.count;
  if (count.size() != h.fields.size()) {
    throw Error(fmt::format("{}: PCD COUNT does not match FIELDS", name), ErrorCode::kInvalidFile);
  }
  if (h.width <= 0 || h.height <= 0) {
    throw Error(fmt::format("{}: PCD WIDTH/HEIGHT missing or not positive", name), ErrorCode::kInvalidFile);
  }
  if (h.width > kMaxWidth || h.height > kMaxHeight || h.width * h.height > kMaxPoints) {
    throw Error(fmt::format("{}: PCD cloud of {} x {} points is larger than facet reads ({} x {}, {} points)", name,
                            h.width, h.height, kMaxWidth, kMaxHeight, kMaxPoints),
                ErrorCode::kInvalidFile);
  }
  if (h.fields.size() > 256) {
    throw Error(fmt::format("{}: PCD header has {} fields (at most 256)", name, h.fields.size()),
                ErrorCode::kInvalidFile);
  }
  if (h.points >= 0 && h.points != h.width * h.height) {
    throw Error(fmt::format("{}: PCD POINTS {} is not WIDTH x HEIGHT = {} x {}", name, h.points, h.width, h.height),
                ErrorCode::kInvalidFile);
  }
  return count;
}

// Fields x, y and z are there, each a float of 4 or 8 bytes.
void checkXyzFields(const PcdHeader& h, const std::string& name) {
  for (const char* f : {"x", "y", "z"}) {
    bool found = false;
    for (std::size_t k = 0; k < h.fields.size(); ++k) {
      if (h.fields[k] == f) {
        found = true;
        if (h.type[k] != 'F' || (h.size[k] != 4 && h.size[k] != 8)) {
          throw Error(fmt::format("{}: PCD field {} is not a float", name, f), ErrorCode::kInvalidFile);
        }
      }
    }
    if (!found) throw Error(fmt::format("{}: PCD file has no field '{}'", name, f), ErrorCode::kInvalidFile);
  }
}

// The size of one point: its bytes and its values, every field's SIZE, TYPE and COUNT checked.
struct PointSize {
  std::size_t bytes = 0;
  std::size_t values = 0;
};

PointSize pointSize(const PcdHeader& h, const std::vector<int>& count, const std::string& name) {
  std::size_t point_size = 0;
  std::size_t values_per_point = 0;
  for (std::size_t k = 0; k < h.fields.size(); ++k) {
    const int s = h.size[k];
    const char t = h.type[k];
    if ((s != 1 && s != 2 && s != 4 && s != 8) || (t != 'I' && t != 'U' && t != 'F') || (t == 'F' && s < 4)) {
      throw Error(fmt::format("{}: PCD field '{}' has an unsupported SIZE {} / TYPE {}", name, h.fields[k], s, t),
                  ErrorCode::kInvalidFile);
    }
    if (count[k] < 1 || count[k] > 4096) {
      throw Error(fmt::format("{}: PCD field '{}' has COUNT {} (1 to 4096 supported)", name, h.fields[k], count[k]),
                  ErrorCode::kInvalidFile);
    }
    point_size += static_cast<std::size_t>(s * count[k]);
    values_per_point += static_cast<std::size_t>(count[k]);
  }
  return {point_size, values_per_point};
}

// The file holds enough data for `npts` points of the DATA kind, which must be one facet reads.
void checkDataSize(std::ifstream& in, const PcdHeader& h, std::size_t npts, std::size_t point_size,
                   std::size_t values_per_point, const std::string& name) {
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<std::size_t>(in.tellg());
  const std::size_t remaining = file_size - std::min(file_size, h.data_offset);
  if (h.data == "binary") {
    if (remaining < npts * point_size) {
      throw Error(fmt::format("{}: PCD file is truncated: {} data bytes, {} points of {} bytes need {}", name,
                              remaining, npts, point_size, npts * point_size),
                  ErrorCode::kInvalidFile);
    }
  } else if (h.data == "binary_compressed") {
    std::uint32_t sizes[2] = {0, 0};
    if (remaining < 8) {
      throw Error(fmt::format("{}: PCD file is truncated (no compressed data)", name), ErrorCode::kInvalidFile);
    }
    in.seekg(static_cast<std::streamoff>(h.data_offset));
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (sizes[1] != npts * point_size) {
      throw Error(fmt::format("{}: PCD compressed data unpacks to {} bytes, {} points of {} bytes need {}", name,
                              sizes[1], npts, point_size, npts * point_size),
                  ErrorCode::kInvalidFile);
    }
    if (remaining - 8 < sizes[0]) {
      throw Error(
          fmt::format("{}: PCD file is truncated: {} of {} compressed bytes present", name, remaining - 8, sizes[0]),
          ErrorCode::kInvalidFile);
    }
    // LZF turns 3 bytes into at most 264: a file that claims more is broken, and PCL would allocate it.
    if (sizes[1] > 100ull * sizes[0] + 1024) {
      throw Error(
          fmt::format("{}: PCD compressed data of {} bytes cannot unpack to {} bytes", name, sizes[0], sizes[1]),
          ErrorCode::kInvalidFile);
    }
  } else if (h.data == "ascii") {
    // Every value takes at least one character and a separator.
    if (remaining < npts * values_per_point * 2) {
      throw Error(fmt::format("{}: PCD file is truncated: {} bytes of text cannot hold {} points of {} values", name,
                              remaining, npts, values_per_point),
                  ErrorCode::kInvalidFile);
    }
  } else {
    throw Error(fmt::format("{}: unknown PCD DATA kind '{}'", name, h.data), ErrorCode::kInvalidFile);
  }
}

// Where x, y and z lie in a point.
struct XyzLayout {
  std::vector<std::size_t> field_offset;  // byte offset of each field inside a point
  std::size_t xyz[3] = {0, 0, 0};         // the fields of x, y and z
};

XyzLayout xyzLayout(const PcdHeader& h, const std::vector<int>& count) {
  XyzLayout layout;
  layout.field_offset.resize(h.fields.size());
  for (std::size_t k = 1; k < h.fields.size(); ++k) {
    layout.field_offset[k] = layout.field_offset[k - 1] + static_cast<std::size_t>(h.size[k - 1] * count[k - 1]);
  }
  for (int c = 0; c < 3; ++c) {
    const char* axis = c == 0 ? "x" : c == 1 ? "y" : "z";
    layout.xyz[c] = static_cast<std::size_t>(std::find(h.fields.begin(), h.fields.end(), axis) - h.fields.begin());
  }
  return layout;
}

void store(OrganizedCloud& cloud, std::size_t i, int c, double value) {
  cloud.points[i][c] = static_cast<float>(value);
}

double fromBytes(const PcdHeader& h, const std::uint8_t* p, std::size_t k) {
  if (h.size[k] == 4) {
    float f;
    std::memcpy(&f, p, sizeof f);
    return static_cast<double>(f);
  }
  double d;
  std::memcpy(&d, p, sizeof d);
  return d;
}

// The body as text: x, y and z parsed from their places among a point's values.
void readAsciiBody(std::ifstream& in, const std::vector<int>& count, const XyzLayout& layout, std::size_t npts,
                   std::size_t values_per_point, const std::string& name, OrganizedCloud& cloud) {
  std::vector<std::size_t> value_index(3);  // index of x / y / z among a point's values
  for (int c = 0; c < 3; ++c) {
    std::size_t v = 0;
    for (std::size_t k = 0; k < layout.xyz[c]; ++k) v += static_cast<std::size_t>(count[k]);
    value_index[static_cast<std::size_t>(c)] = v;
  }
  std::string token;
  for (std::size_t i = 0; i < npts; ++i) {
    for (std::size_t v = 0; v < values_per_point; ++v) {
      if (!(in >> token)) {
        throw Error(fmt::format("{}: PCD file is truncated: text ends at point {} of {}", name, i, npts),
                    ErrorCode::kInvalidFile);
      }
      for (int c = 0; c < 3; ++c) {
        if (value_index[static_cast<std::size_t>(c)] != v) continue;
        char* end = nullptr;
        const double value = std::strtod(token.c_str(), &end);
        if (end == token.c_str() || *end != '\0') {
          throw Error(fmt::format("{}: PCD point {}: '{}' is not a number", name, i, token.substr(0, 20)),
                      ErrorCode::kInvalidFile);
        }
        store(cloud, i, c, value);
      }
    }
  }
}

// The body as bytes: binary (points one after another) or binary_compressed (LZF of the fields one
// after another, a structure of arrays); x, y and z decoded from their fields.
void readBinaryBody(std::ifstream& in, const PcdHeader& h, const std::vector<int>& count, const XyzLayout& layout,
                    std::size_t npts, std::size_t point_size, const std::string& name, OrganizedCloud& cloud) {
  std::vector<std::uint8_t> body;
  if (h.data == "binary") {
    body.resize(npts * point_size);
    in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  } else {  // binary_compressed: LZF of the fields one after another (structure of arrays)
    std::uint32_t sizes[2] = {0, 0};
    in.read(reinterpret_cast<char*>(sizes), 8);
    std::vector<std::uint8_t> packed(sizes[0]);
    in.read(reinterpret_cast<char*>(packed.data()), static_cast<std::streamsize>(packed.size()));
    body.resize(sizes[1]);
    if (!in || lzfDecompress(packed, body) != body.size()) {
      throw Error(fmt::format("{}: PCD compressed data is corrupt (LZF does not unpack to {} bytes)", name, sizes[1]),
                  ErrorCode::kInvalidFile);
    }
  }
  if (!in) throw Error(fmt::format("{}: PCD data could not be read", name), ErrorCode::kInvalidFile);
  const bool soa = h.data == "binary_compressed";
  for (int c = 0; c < 3; ++c) {
    const std::size_t k = layout.xyz[c];
    const std::size_t stride = soa ? static_cast<std::size_t>(h.size[k] * count[k]) : point_size;
    const std::size_t start = soa ? layout.field_offset[k] * npts : layout.field_offset[k];
    for (std::size_t i = 0; i < npts; ++i) store(cloud, i, c, fromBytes(h, body.data() + start + i * stride, k));
  }
}

}  // namespace

OrganizedCloud loadPcd(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the PCD file", path.string()), ErrorCode::kInvalidFile);
  const PcdHeader h = readHeader(path, in);
  const std::string name = path.string();
  const std::vector<int> count = checkedCounts(h, name);
  checkXyzFields(h, name);
  const PointSize point = pointSize(h, count, name);
  const auto npts = static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height);
  checkDataSize(in, h, npts, point.bytes, point.values, name);
  // The body is read here from the checked header, not by PCL: PCL 1.13's PCDReader crashed on fuzzed
  // files that pass every check above (docs/bad_inputs.md).
  const XyzLayout layout = xyzLayout(h, count);
  OrganizedCloud cloud;
  cloud.width = static_cast<int>(h.width);
  cloud.height = static_cast<int>(h.height);
  cloud.points.resize(npts);
  in.clear();
  in.seekg(static_cast<std::streamoff>(h.data_offset));
  if (h.data == "ascii") {
    readAsciiBody(in, count, layout, npts, point.values, name, cloud);
  } else {
    readBinaryBody(in, h, count, layout, npts, point.bytes, name, cloud);
  }
  for (auto& p : cloud.points) {
    if (!p.allFinite()) p.setConstant(std::numeric_limits<float>::quiet_NaN());
  }
  return cloud;
}

void savePcd(const OrganizedCloud& cloud, const std::filesystem::path& path) {
  if (cloud.points.size() != static_cast<std::size_t>(cloud.width) * static_cast<std::size_t>(cloud.height) ||
      cloud.points.empty()) {
    throw Error(fmt::format("savePcd: cloud is empty or its size does not match {} x {}", cloud.width, cloud.height));
  }
  pcl::PointCloud<pcl::PointXYZ> out;
  out.width = static_cast<std::uint32_t>(cloud.width);
  out.height = static_cast<std::uint32_t>(cloud.height);
  out.is_dense = false;
  out.points.resize(cloud.points.size());
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    out.points[i].x = cloud.points[i].x();
    out.points[i].y = cloud.points[i].y();
    out.points[i].z = cloud.points[i].z();
  }
  if (pcl::io::savePCDFileBinary(path.string(), out) < 0) {
    throw Error(fmt::format("{}: cannot write the PCD file", path.string()), ErrorCode::kInvalidFile);
  }
}

}  // namespace facet::recon
