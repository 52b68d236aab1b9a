#pragma once
/// @file
/// Files for reconstruction: PCD clouds, 16-bit depth PNGs, intrinsics, poses, the table config, and a
/// picture of the segments.

#include <facet/recon/cloud.hpp>
#include <facet/recon/reconstruct.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace facet::recon {

/// Reads an organized PCD cloud (fields x y z, float; ascii, binary or binary_compressed). The header
/// and the data size are checked before the file reaches PCL; throws facet::Error naming the file on
/// a missing, truncated or non-PCD file, or a cloud without x/y/z.
OrganizedCloud loadPcd(const std::filesystem::path& path);
/// Writes a binary PCD (x y z).
void savePcd(const OrganizedCloud& cloud, const std::filesystem::path& path);

/// A 16-bit single-channel image, row-major.
struct DepthImage16 {
  int width = 0;
  int height = 0;
  std::vector<std::uint16_t> data;
};
/// Reads a 16-bit greyscale PNG (values as stored; no gamma). Throws facet::Error on other formats.
DepthImage16 loadDepthPng(const std::filesystem::path& path);
void saveDepthPng(const DepthImage16& image, const std::filesystem::path& path);

/// Intrinsics from a text file with a 3 × 3 matrix (9 numbers) or a JSON file with "K" (3 × 3) or
/// "fx", "fy", "cx", "cy" (optionally "width", "height", possibly inside an "intrinsics" object).
sensor::PinholeCamera loadIntrinsics(const std::filesystem::path& path);
/// A pose T_world_cam from four lines of four numbers (row-major, metres); checked to be rigid.
Eigen::Isometry3d loadPoseTxt(const std::filesystem::path& path);
/// Table config JSON: {"plane": {"normal": [..], "offset_m": d}, "extent": [[x,y,z], ...],
/// "normal_tol_rad": .., "offset_tol_m": ..} in the world frame.
TableConfig loadTableConfig(const std::filesystem::path& path);

/// RGB picture of the segments (face colours) over the depth image (grey, near = bright).
void saveSegmentsPng(const OrganizedCloud& cloud, const ReconstructResult& result, const std::filesystem::path& path);

}  // namespace facet::recon
