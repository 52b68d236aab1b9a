// PCD reading and writing. The only translation unit of the library that includes PCL; the header is
// checked here first so that a truncated or foreign file gets a clear error instead of PCL's console noise.
#include <fmt/format.h>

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
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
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
  for (std::size_t k = 0; k < h.fields.size(); ++k) point_size += static_cast<std::size_t>(h.size[k] * count[k]);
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
  } else if (h.data != "ascii") {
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
