// The dot plate rendered into a grey image: exact perspective (every sample is a ray meeting the
// plate's plane), area coverage by supersampling the pixels an edge crosses, then the optics
// (Gaussian blur, vignetting, an optional glare) and the sensor (read and shot noise, 8 bits).
#include "facet/calib/plate_image.hpp"
#include "facet/core/error.hpp"

#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace facet::calib {

namespace {

constexpr double kBackGrey = 60.0;          // a plate seen from behind: plain, darker
constexpr double kTextureAmplitude = 25.0;  // background texture, grey levels
constexpr int kClutterDiscs = 8;            // dark discs on the background, 3 to 12 px radius
constexpr double kClutterGrey = 40.0;
constexpr double kShotNoise = 0.05;   // variance per grey level
constexpr double kGlareGain = 140.0;  // grey levels at the glare's centre

// What one plate looks like along a ray, with the edge distance that decides supersampling.
struct PlateView {
  Eigen::Matrix3d R_plate_cam;  // R_cam_plateᵀ
  Eigen::Vector3d t;            // plate origin in the camera
  Eigen::Vector3d n;            // plate normal in the camera
  bool front = true;            // the camera is on the plate's +z side
};

struct Sample {
  int plate = -1;  // which plate the ray meets first, −1: background
  double grey = 0.0;
  double margin = 0.0;  // distance (m, in the plate) to the nearest edge: dot rim or plate border
  double depth = 0.0;
  Eigen::Vector2d q = Eigen::Vector2d::Zero();  // where on the plate (m)
};

class PlateScene {
 public:
  PlateScene(const sensor::PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_cam_plates,
             const DotPlate& plate, const PlateImageParams& params)
      : camera_(camera), plate_(plate), params_(params) {
    for (const Eigen::Isometry3d& T : T_cam_plates) {
      PlateView v;
      v.R_plate_cam = T.linear().transpose();
      v.t = T.translation();
      v.n = T.linear().col(2);
      v.front = v.t.dot(v.n) < 0.0;
      views_.push_back(v);
    }
    half_w_ = 0.5 * (plate.cols - 1) * plate.spacing_m + plate.border_m;
    half_h_ = 0.5 * (plate.rows - 1) * plate.spacing_m + plate.border_m;
  }

  Sample at(double x, double y) const {
    const Eigen::Vector3d d((x - camera_.cx) / camera_.fx, (y - camera_.cy) / camera_.fy, 1.0);
    Sample best;
    for (std::size_t k = 0; k < views_.size(); ++k) {
      const PlateView& v = views_[k];
      const double nd = v.n.dot(d);
      if (std::abs(nd) < 1e-12) continue;
      const double s = v.n.dot(v.t) / nd;
      if (!(s > 0.0) || (best.plate >= 0 && s >= best.depth)) continue;
      const Eigen::Vector3d q = v.R_plate_cam * (s * d - v.t);
      const double edge = std::min(half_w_ - std::abs(q.x()), half_h_ - std::abs(q.y()));
      if (edge < 0.0) continue;
      Sample out;
      out.plate = static_cast<int>(k);
      out.depth = s;
      out.q = q.head<2>();
      if (!v.front) {
        out.grey = kBackGrey;
        out.margin = edge;
      } else {
        shadeFront(q.x(), q.y(), edge, out);
      }
      best = out;
    }
    return best;
  }

 private:
  void shadeFront(double qx, double qy, double edge, Sample& out) const {
    const double s = plate_.spacing_m;
    const int c = std::clamp(static_cast<int>(std::lround(qx / s + 0.5 * (plate_.cols - 1))), 0, plate_.cols - 1);
    const int r = std::clamp(static_cast<int>(std::lround(qy / s + 0.5 * (plate_.rows - 1))), 0, plate_.rows - 1);
    const double dx = qx - (c - 0.5 * (plate_.cols - 1)) * s;
    const double dy = qy - (r - 0.5 * (plate_.rows - 1)) * s;
    const bool marker =
        !plate_.code.empty() && plate_.code[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] == 'O';
    const double radius = 0.5 * (marker ? plate_.marker_diameter_m : plate_.dot_diameter_m);
    const double rim = std::hypot(dx, dy) - radius;
    out.grey = rim < 0.0 ? params_.dot_grey : params_.plate_grey;
    out.margin = std::min(edge, std::abs(rim));
  }

  const sensor::PinholeCamera& camera_;
  const DotPlate& plate_;
  const PlateImageParams& params_;
  std::vector<PlateView> views_;
  double half_w_ = 0.0;
  double half_h_ = 0.0;
};

void checkParams(const sensor::PinholeCamera& camera, const PlateImageParams& p) {
  if (camera.width < 8 || camera.height < 8 || !(camera.fx > 0.0) || !(camera.fy > 0.0))
    throw Error(fmt::format("plate image: camera {} × {} px, fx {}, fy {} is not a camera", camera.width, camera.height,
                            camera.fx, camera.fy));
  if (p.supersample < 1 || p.supersample > 32)
    throw Error(fmt::format("plate image: supersample {} must lie in 1..32", p.supersample));
  if (!(p.blur_sigma_px >= 0.0) || !(p.noise_sigma >= 0.0) || !(p.vignetting >= 0.0 && p.vignetting < 1.0))
    throw Error(fmt::format("plate image: blur {} px, noise {}, vignetting {} out of range", p.blur_sigma_px,
                            p.noise_sigma, p.vignetting));
}

// The background's own pattern: a smooth texture and a few dark discs of clutter.
cv::Mat renderBackground(const sensor::PinholeCamera& camera, const PlateImageParams& p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double ph1 = 6.28 * unit(rng), ph2 = 6.28 * unit(rng), ph3 = 6.28 * unit(rng);
  // Separable: sin(x/37) cos(y/53) and sin((x+y)/23) from tables over x, y and x + y.
  std::vector<double> sx(static_cast<std::size_t>(camera.width)), cy(static_cast<std::size_t>(camera.height)),
      sxy(static_cast<std::size_t>(camera.width + camera.height));
  for (int x = 0; x < camera.width; ++x) sx[static_cast<std::size_t>(x)] = std::sin(x / 37.0 + ph1);
  for (int y = 0; y < camera.height; ++y) cy[static_cast<std::size_t>(y)] = std::cos(y / 53.0 + ph2);
  for (int k = 0; k < camera.width + camera.height; ++k) sxy[static_cast<std::size_t>(k)] = std::sin(k / 23.0 + ph3);
  cv::Mat bg(camera.height, camera.width, CV_32F);
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      bg.at<float>(y, x) =
          static_cast<float>(p.background_grey + kTextureAmplitude * (0.6 * sx[static_cast<std::size_t>(x)] *
                                                                          cy[static_cast<std::size_t>(y)] +
                                                                      0.4 * sxy[static_cast<std::size_t>(x + y)]));
  for (int k = 0; k < kClutterDiscs; ++k) {
    const cv::Point centre(static_cast<int>(unit(rng) * camera.width), static_cast<int>(unit(rng) * camera.height));
    cv::circle(bg, centre, 3 + static_cast<int>(9.0 * unit(rng)), cv::Scalar(kClutterGrey), cv::FILLED, cv::LINE_AA);
  }
  return bg;
}

}  // namespace

GreyImage renderPlateImage(const sensor::PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_cam_plates,
                           const DotPlate& plate, const PlateImageParams& params) {
  checkParams(camera, params);
  validatePlate(plate);
  std::mt19937_64 rng(params.seed);
  cv::Mat img = renderBackground(camera, params, rng);
  const PlateScene scene(camera, T_cam_plates, plate, params);

  // The ray through every pixel centre once (one ring beyond the image for the neighbours). A pixel
  // whose centre lies farther from every edge than the pixel's footprint on the plate (how far the
  // neighbours' samples land) is uniform; a background pixel is when its neighbours are too; the
  // others are supersampled.
  const int W = camera.width, H = camera.height, S = params.supersample;
  std::vector<Sample> centres(static_cast<std::size_t>(W + 2) * static_cast<std::size_t>(H + 2));
  auto at = [&](int x, int y) -> Sample& {
    return centres[static_cast<std::size_t>(y + 1) * static_cast<std::size_t>(W + 2) + static_cast<std::size_t>(x + 1)];
  };
  for (int y = -1; y <= H; ++y)
    for (int x = -1; x <= W; ++x) at(x, y) = scene.at(x, y);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const Sample& c = at(x, y);
      if (c.plate < 0) {
        if (at(x - 1, y).plate < 0 && at(x + 1, y).plate < 0 && at(x, y - 1).plate < 0 && at(x, y + 1).plate < 0)
          continue;
      } else {
        const Sample& dx = at(x + 1, y);
        const Sample& dy = at(x, y + 1);
        const bool same = dx.plate == c.plate && dy.plate == c.plate;
        const double footprint = same ? std::max((dx.q - c.q).norm(), (dy.q - c.q).norm()) : 0.0;
        if (same && c.margin > footprint) {
          img.at<float>(y, x) = static_cast<float>(c.grey);
          continue;
        }
      }
      double sum = 0.0;
      const float under = img.at<float>(y, x);
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < S; ++i) {
          const Sample s = scene.at(x - 0.5 + (i + 0.5) / S, y - 0.5 + (j + 0.5) / S);
          sum += s.plate >= 0 ? s.grey : under;
        }
      img.at<float>(y, x) = static_cast<float>(sum / (S * S));
    }
  }

  if (params.blur_sigma_px > 0.0) cv::GaussianBlur(img, img, cv::Size(0, 0), params.blur_sigma_px);
  const double r_corner =
      std::hypot(std::max(camera.cx, camera.width - 1 - camera.cx), std::max(camera.cy, camera.height - 1 - camera.cy));
  std::normal_distribution<double> gauss(0.0, 1.0);
  GreyImage out;
  out.width = camera.width;
  out.height = camera.height;
  out.pixels.resize(static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height));
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      const double rho = std::hypot(x - camera.cx, y - camera.cy) / r_corner;
      double v = img.at<float>(y, x) * (1.0 - params.vignetting * rho * rho);
      if (params.glare) {
        const double g2 = (Eigen::Vector2d(x, y) - params.glare_px).squaredNorm();
        v += kGlareGain * std::exp(-0.5 * g2 / (params.glare_radius_px * params.glare_radius_px));
      }
      v += std::sqrt(params.noise_sigma * params.noise_sigma + kShotNoise * std::max(0.0, v)) * gauss(rng);
      const int xo = params.mirror ? camera.width - 1 - x : x;
      out.pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(camera.width) + static_cast<std::size_t>(xo)] =
          static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  return out;
}

}  // namespace facet::calib
