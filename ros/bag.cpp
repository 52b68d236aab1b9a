// A ROS 1 bag as a recorded sequence (facet's side, C++20): see bag.hpp. The ROS side is
// bag_reader.cpp (C++17).
#include "bag.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "bag_reader.hpp"
#include "core/file_error.hpp"
#include "facet/core/error.hpp"
#include "messages.hpp"

namespace facet::rosio {
namespace {}  // namespace

struct BagSequence::Impl {
  std::filesystem::path path;
  BagOptions options;
  std::string topic;
  std::unique_ptr<BagReader> reader;
  std::vector<BagView> views;
  std::optional<sensor::PinholeCamera> camera;

  [[noreturn]] void refuse(const std::string& what) const {
    throw Error(fmt::format("{}: {}", path.string(), what), ErrorCode::kInvalidFile);
  }
  recon::OrganizedCloud cloud(std::size_t k, const sensor::PinholeCamera& camera, double depth_scale_m) const;
};

BagSequence::BagSequence() : impl_(std::make_unique<Impl>()) {}
BagSequence::~BagSequence() = default;
BagSequence::BagSequence(BagSequence&&) noexcept = default;
BagSequence& BagSequence::operator=(BagSequence&&) noexcept = default;

BagSequence BagSequence::open(const std::filesystem::path& path, const BagOptions& options) {
  return core::asFileError([&] { return openBag(path, options); });
}

BagSequence BagSequence::openBag(const std::filesystem::path& path, const BagOptions& options) {
  BagSequence s;
  Impl& b = *s.impl_;
  b.path = path;
  b.options = options;
  b.topic = options.cloud_topic.empty() ? options.depth_topic : options.cloud_topic;
  BagReaderOptions r{.topic = b.topic,
                     .clouds = !options.cloud_topic.empty(),
                     .info_topic = options.info_topic.empty() ? plain::infoTopicBeside(b.topic) : options.info_topic,
                     .world_frame = options.world_frame,
                     .camera_frame = options.camera_frame,
                     .max_tf_gap_s = options.max_tf_gap_s};
  if (!(options.max_tf_gap_s > 0))
    throw Error(fmt::format("--tf-max-gap must be positive, got {}", options.max_tf_gap_s));
  try {
    b.reader = std::make_unique<BagReader>(path.string(), r);
  } catch (const std::runtime_error& e) {
    b.refuse(e.what());
  }
  if (const auto& info = b.reader->cameraInfo()) {
    try {
      b.camera = cameraFromInfo(info->K, info->width, info->height);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("{}: {} at t = {:.6f} s", path.string(), r.info_topic, info->stamp_s));
    }
  }
  for (std::size_t k = 0; k < b.reader->messages().size(); ++k) {
    const BagMessage& m = b.reader->messages()[k];
    if (options.cloud_topic.empty()) {
      try {
        checkDepthEncoding(m.encoding);
      } catch (const Error& e) {
        throw e.withContext(fmt::format("{}: {} at t = {:.6f} s", path.string(), b.topic, m.stamp_s));
      }
    }
    b.views.push_back(
        BagView{fmt::format("frame-{:06d}", k), m.stamp_s, m.frame_id, isometryFromMatrix(m.T_world_cam)});
  }
  return s;
}

const std::vector<BagView>& BagSequence::views() const { return impl_->views; }
const std::optional<sensor::PinholeCamera>& BagSequence::camera() const { return impl_->camera; }

recon::OrganizedCloud BagSequence::cloud(std::size_t k, const sensor::PinholeCamera& camera,
                                         double depth_scale_m) const {
  return core::asFileError([&] { return impl_->cloud(k, camera, depth_scale_m); });
}

recon::OrganizedCloud BagSequence::Impl::cloud(std::size_t k, const sensor::PinholeCamera& cam,
                                               double depth_scale_m) const {
  try {
    if (!options.cloud_topic.empty()) {
      recon::OrganizedCloud c = cloudFromPointCloud(reader->cloud(k));
      if (cam.width > 0 && (c.width != cam.width || c.height != cam.height)) {
        throw Error(fmt::format("the cloud is {} x {}, the camera {} x {}", c.width, c.height, cam.width, cam.height));
      }
      return c;
    }
    return cloudFromImage(reader->image(k), cam, depth_scale_m);
  } catch (const Error& e) {
    throw e.withContext(fmt::format("{}: {} at t = {:.6f} s", path.string(), topic, views.at(k).stamp_s));
  }
}

std::string BagSequence::describe() const {
  return fmt::format("{} ({} {}, {} messages, world frame {})", impl_->path.string(),
                     impl_->options.cloud_topic.empty() ? "depth" : "clouds", impl_->topic, impl_->views.size(),
                     impl_->reader->worldFrame());
}

}  // namespace facet::rosio
