// PCD reading and writing. The only translation unit of the library that includes PCL; the header is
// checked here first so that a truncated or foreign file gets a clear error instead of PCL's console noise.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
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
    if (line.empty() || std::isspace(static_cast<unsigned char>(line[0])) != 0) {
      throw Error(fmt::format("{}: not a PCD file (blank or indented line in the header)", path.string()));
    }
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
      throw Error(fmt::format("{}: PCD header line {} appears twice", path.string(), key));
    }
    seen.push_back(key);
    auto ints = [&](std::vector<int>& out) {
      int x;
      while (ss >> x) out.push_back(x);
    };
    if (key == "VERSION" || key == "VIEWPOINT") {
      any = true;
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
      ss >> h.width;
    } else if (key == "HEIGHT") {
      ss >> h.height;
    } else if (key == "POINTS") {
      ss >> h.points;
    } else if (key == "DATA") {
      ss >> h.data;
      h.data_offset = static_cast<std::size_t>(in.tellg());
      break;
    } else {
      throw Error(fmt::format("{}: not a PCD file (unexpected header line '{}')", path.string(), line.substr(0, 40)));
    }
    any = true;
  }
  if (!any || h.data.empty()) throw Error(fmt::format("{}: not a PCD file (no DATA line in the header)", path.string()));
  return h;
}

}  // namespace

OrganizedCloud loadPcd(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the PCD file", path.string()));
  const PcdHeader h = readHeader(path, in);
  const std::string name = path.string();
  if (h.fields.empty() || h.size.size() != h.fields.size() || h.type.size() != h.fields.size()) {
    throw Error(fmt::format("{}: PCD header is inconsistent ({} fields, {} sizes, {} types)", name, h.fields.size(),
                            h.size.size(), h.type.size()));
  }
  std::vector<int> count = h.count.empty() ? std::vector<int>(h.fields.size(), 1) : h.count;
  if (count.size() != h.fields.size()) throw Error(fmt::format("{}: PCD COUNT does not match FIELDS", name));
  if (h.width <= 0 || h.height <= 0) throw Error(fmt::format("{}: PCD WIDTH/HEIGHT missing or not positive", name));
  if (h.width > kMaxWidth || h.height > kMaxHeight || h.width * h.height > kMaxPoints) {
    throw Error(fmt::format("{}: PCD cloud of {} x {} points is larger than facet reads ({} x {}, {} points)", name,
                            h.width, h.height, kMaxWidth, kMaxHeight, kMaxPoints));
  }
  if (h.fields.size() > 256) throw Error(fmt::format("{}: PCD header has {} fields (at most 256)", name, h.fields.size()));
  if (h.points >= 0 && h.points != h.width * h.height) {
    throw Error(fmt::format("{}: PCD POINTS {} is not WIDTH x HEIGHT = {} x {}", name, h.points, h.width, h.height));
  }
  for (const char* f : {"x", "y", "z"}) {
    bool found = false;
    for (std::size_t k = 0; k < h.fields.size(); ++k) {
      if (h.fields[k] == f) {
        found = true;
        if (h.type[k] != 'F' || (h.size[k] != 4 && h.size[k] != 8)) {
          throw Error(fmt::format("{}: PCD field {} is not a float", name, f));
        }
      }
    }
    if (!found) throw Error(fmt::format("{}: PCD file has no field '{}'", name, f));
  }
  std::size_t point_size = 0;
  std::size_t values_per_point = 0;
  for (std::size_t k = 0; k < h.fields.size(); ++k) {
    const int s = h.size[k];
    const char t = h.type[k];
    if ((s != 1 && s != 2 && s != 4 && s != 8) || (t != 'I' && t != 'U' && t != 'F') || (t == 'F' && s < 4)) {
      throw Error(fmt::format("{}: PCD field '{}' has an unsupported SIZE {} / TYPE {}", name, h.fields[k], s, t));
    }
    if (count[k] < 1 || count[k] > 4096) {
      throw Error(fmt::format("{}: PCD field '{}' has COUNT {} (1 to 4096 supported)", name, h.fields[k], count[k]));
    }
    point_size += static_cast<std::size_t>(s * count[k]);
    values_per_point += static_cast<std::size_t>(count[k]);
  }
  const auto npts = static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height);
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<std::size_t>(in.tellg());
  const std::size_t remaining = file_size - std::min(file_size, h.data_offset);
  if (h.data == "binary") {
    if (remaining < npts * point_size) {
      throw Error(fmt::format("{}: PCD file is truncated: {} data bytes, {} points of {} bytes need {}", name, remaining,
                              npts, point_size, npts * point_size));
    }
  } else if (h.data == "binary_compressed") {
    std::uint32_t sizes[2] = {0, 0};
    if (remaining < 8) throw Error(fmt::format("{}: PCD file is truncated (no compressed data)", name));
    in.seekg(static_cast<std::streamoff>(h.data_offset));
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (sizes[1] != npts * point_size) {
      throw Error(fmt::format("{}: PCD compressed data unpacks to {} bytes, {} points of {} bytes need {}", name,
                              sizes[1], npts, point_size, npts * point_size));
    }
    if (remaining - 8 < sizes[0]) {
      throw Error(fmt::format("{}: PCD file is truncated: {} of {} compressed bytes present", name, remaining - 8,
                              sizes[0]));
    }
    // LZF turns 3 bytes into at most 264: a file that claims more is broken, and PCL would allocate it.
    if (sizes[1] > 100ull * sizes[0] + 1024) {
      throw Error(fmt::format("{}: PCD compressed data of {} bytes cannot unpack to {} bytes", name, sizes[0], sizes[1]));
    }
  } else if (h.data == "ascii") {
    // Every value takes at least one character and a separator.
    if (remaining < npts * values_per_point * 2) {
      throw Error(fmt::format("{}: PCD file is truncated: {} bytes of text cannot hold {} points of {} values", name,
                              remaining, npts, values_per_point));
    }
  } else {
    throw Error(fmt::format("{}: unknown PCD DATA kind '{}'", name, h.data));
  }
  in.close();

  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(name, blob) < 0) throw Error(fmt::format("{}: PCL could not read the PCD file", name));
  int off[3] = {-1, -1, -1};
  int dt[3] = {0, 0, 0};
  for (const auto& f : blob.fields) {
    const int k = f.name == "x" ? 0 : f.name == "y" ? 1 : f.name == "z" ? 2 : -1;
    if (k >= 0) {
      off[k] = static_cast<int>(f.offset);
      dt[k] = f.datatype;
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (off[k] < 0 || (dt[k] != pcl::PCLPointField::FLOAT32 && dt[k] != pcl::PCLPointField::FLOAT64)) {
      throw Error(fmt::format("{}: PCD cloud lacks float x/y/z after reading", name));
    }
    const std::size_t bytes = dt[k] == pcl::PCLPointField::FLOAT32 ? 4 : 8;
    if (static_cast<std::size_t>(off[k]) + bytes > blob.point_step) {
      throw Error(fmt::format("{}: PCD field offsets run past the point size after reading", name));
    }
  }
  if (static_cast<long>(blob.width) != h.width || static_cast<long>(blob.height) != h.height) {
    throw Error(fmt::format("{}: PCL read {} x {} points where the header says {} x {}", name, blob.width, blob.height,
                            h.width, h.height));
  }
  OrganizedCloud cloud;
  cloud.width = static_cast<int>(blob.width);
  cloud.height = static_cast<int>(blob.height);
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step) throw Error(fmt::format("{}: PCD data shorter than its header says", name));
  cloud.points.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* base = blob.data.data() + i * blob.point_step;
    for (int k = 0; k < 3; ++k) {
      double value;
      if (dt[k] == pcl::PCLPointField::FLOAT32) {
        float f;
        std::memcpy(&f, base + off[k], sizeof f);
        value = f;
      } else {
        std::memcpy(&value, base + off[k], sizeof value);
      }
      cloud.points[i][k] = static_cast<float>(value);
    }
    if (!cloud.points[i].allFinite()) cloud.points[i].setConstant(std::numeric_limits<float>::quiet_NaN());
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
    throw Error(fmt::format("{}: cannot write the PCD file", path.string()));
  }
}

}  // namespace facet::recon
