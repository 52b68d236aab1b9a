// The plate in images: rendered views of the simulated calibration poses through detection to the
// hand-eye, and the images that must be refused by name.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "facet/calib/hand_eye.hpp"
#include "facet/calib/hand_eye_sim.hpp"
#include "facet/calib/image_views.hpp"
#include "facet/calib/plate_image.hpp"
#include "facet/core/error.hpp"
#include "test_util.hpp"

using namespace facet::calib;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// 20 stereo views with at least 60 % of the plate in both images, noise-free dots as the truth.
const HandEyeObservations& truth() {
  static const HandEyeObservations obs = simulateObservations(imageSetSimulation(20, 3));
  return obs;
}

const std::vector<ViewImages>& images() {
  static const std::vector<ViewImages> out = renderObservationImages(truth());
  return out;
}

struct DotErrors {
  double sum_sq = 0.0;
  int n = 0;
  double worst = 0.0;
};

void accumulate(const std::vector<Eigen::Vector2d>& truth_px, const std::vector<bool>& truth_seen,
                const PlateDetection& d, DotErrors& e) {
  for (std::size_t k = 0; k < d.seen.size(); ++k) {
    if (!d.seen[k]) continue;
    ASSERT_TRUE(dotSeen(truth_seen, k)) << "dot " << k << " detected outside the image";
    const double err = (d.dots_px[k] - truth_px[k]).norm();
    e.sum_sq += err * err;
    e.worst = std::max(e.worst, err);
    ++e.n;
  }
}

Eigen::Isometry3d plateAt(double x, double y, double z, double tilt_deg, double turn_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Facing the camera: the plate's +z towards −z of the camera, then tilted and turned.
  T.linear() = (Eigen::AngleAxisd(turn_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(std::numbers::pi + tilt_deg * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

}  // namespace

TEST(PlateImage, RenderedCalibrationViewsDetectedToATenthOfAPixel) {
  const HandEyeObservations& obs = truth();
  int partial = 0;
  for (const HandEyeView& v : obs.views) partial += v.seen_left.empty() && v.seen_right.empty() ? 0 : 1;
  EXPECT_GE(partial, 3) << "the set must hold views with the plate cut by the border";
  fmt::print("plate images: {} of {} poses with the plate cut by the border\n", partial, obs.views.size());

  DotErrors errors;
  int detected = 0, attempted = 0, min_margin = INT32_MAX;
  HandEyeObservations measured = obs;
  measured.ground_truth.reset();
  std::vector<HandEyeView> kept;
  for (std::size_t v = 0; v < obs.views.size(); ++v) {
    const PlateDetection left = detectPlate(images()[v].left, obs.plate);
    const PlateDetection right = detectPlate(images()[v].right, obs.plate);
    attempted += 2;
    detected += (left.ok() ? 1 : 0) + (right.ok() ? 1 : 0);
    if (!left.ok()) ADD_FAILURE() << "view " << v << " left: " << left.message;
    if (!right.ok()) ADD_FAILURE() << "view " << v << " right: " << right.message;
    for (const PlateDetection* d : {&left, &right})
      if (d->ok()) min_margin = std::min(min_margin, d->identity_margin);
    if (left.ok()) accumulate(obs.views[v].dots_left_px, obs.views[v].seen_left, left, errors);
    if (right.ok()) accumulate(obs.views[v].dots_right_px, obs.views[v].seen_right, right, errors);
    if (auto view = viewFromDetections(obs.views[v].q_rad, left, &right)) kept.push_back(*view);
  }
  measured.views = kept;
  const double rms = std::sqrt(errors.sum_sq / std::max(1, errors.n));
  fmt::print(
      "plate images: {} of {} detected, {} dots, centre error RMS {:.4f} px, worst {:.3f} px; identity margin "
      "at least {}\n",
      detected, attempted, errors.n, rms, errors.worst, min_margin);
  EXPECT_GE(detected, static_cast<int>(std::ceil(0.95 * attempted)));
  EXPECT_LE(rms, 0.1);
  EXPECT_LT(errors.worst, 0.5) << "a dot was identified as another";

  const HandEyeResult r = calibrateHandEye(measured);
  const double rot = rotationErrorDeg(r.T_flange_cam, obs.ground_truth->T_flange_cam);
  const double trans = translationErrorMm(r.T_flange_cam, obs.ground_truth->T_flange_cam);
  fmt::print("hand-eye from detected dots: {:.5f} deg, {:.4f} mm (RMS {:.3f} px, {} views)\n", rot, trans, r.rms_px,
             r.num_views);
  EXPECT_LE(rot, 0.01);
  EXPECT_LE(trans, 0.1);
  // Today 0.0004° / 0.006 mm; with the correction of each disc's perspective shift taken out of the
  // code once, 0.0018° / 0.055 mm.
  EXPECT_LE(trans, 0.02) << "the dots' perspective shift is no longer removed?";
}

TEST(PlateImage, TurnedTiltedAndPartialPlatesIdentified) {
  const auto cam = facet::sensor::nominalEnsensoN10().camera.left;
  const DotPlate plate;
  const std::vector<Eigen::Vector3d> dots = plateDots(plate);
  for (double turn : {0.0, 90.0, 180.0, 270.0, 33.0}) {
    for (double x : {0.0, 0.30}) {  // 0.30 m aside: the plate cut by the image's right border
      const Eigen::Isometry3d T = plateAt(x, 0.0, 0.55, 25.0, turn);
      PlateImageParams ip;
      ip.seed = static_cast<std::uint64_t>(turn + 10 * x);
      const PlateDetection d = detectPlate(renderPlateImage(cam, {T}, plate, ip), plate);
      ASSERT_TRUE(d.ok()) << "turn " << turn << ", x " << x << ": " << d.message;
      for (std::size_t k = 0; k < dots.size(); ++k) {
        if (!d.seen[k]) continue;
        const auto truth_px = project(cam, T * dots[k]);
        ASSERT_TRUE(truth_px);
        EXPECT_LT((d.dots_px[k] - *truth_px).norm(), 0.3) << "turn " << turn << ", dot " << k;
      }
      if (x > 0.0) {
        EXPECT_LT(d.num_seen, static_cast<int>(dots.size())) << "turn " << turn;
        EXPECT_GE(d.num_seen, 20) << "turn " << turn;
      }
    }
  }
}

TEST(PlateImage, BadImagesRefusedByName) {
  const auto cam = facet::sensor::nominalEnsensoN10().camera.left;
  const DotPlate plate;
  const Eigen::Isometry3d T = plateAt(0.0, 0.0, 0.6, 15.0, 10.0);

  const PlateDetection none = detectPlate(renderPlateImage(cam, {}, plate), plate);
  EXPECT_EQ(none.rejection, PlateRejection::kNoPlate) << none.message;
  EXPECT_NE(none.message.find("no plate"), std::string::npos);

  PlateImageParams mirrored;
  mirrored.mirror = true;
  const PlateDetection m = detectPlate(renderPlateImage(cam, {T}, plate, mirrored), plate);
  EXPECT_EQ(m.rejection, PlateRejection::kMirrored) << m.message;

  const PlateDetection two = detectPlate(
      renderPlateImage(cam, {plateAt(-0.15, 0.0, 0.9, 10.0, 0.0), plateAt(0.15, 0.0, 0.9, 10.0, 0.0)}, plate), plate);
  EXPECT_EQ(two.rejection, PlateRejection::kSeveralPlates) << two.message;

  // A plate too far away to read: too small dots are no grid, or too few of them.
  const PlateDetection far = detectPlate(renderPlateImage(cam, {plateAt(0.0, 0.0, 6.0, 0.0, 0.0)}, plate), plate);
  EXPECT_FALSE(far.ok());

  const std::string path = (std::filesystem::temp_directory_path() / "facet_empty_plate.png").string();
  { std::ofstream(path, std::ios::trunc); }
  try {
    loadGreyPng(path);
    ADD_FAILURE() << "an empty file was read as an image";
  } catch (const facet::Error& e) {
    EXPECT_EQ(e.code(), facet::ErrorCode::kInvalidFile);
    EXPECT_NE(std::string(e.what()).find("facet_empty_plate.png: the image file is empty"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
  auto fileError = [](const std::string& name, const std::string& bytes) {
    const auto p = std::filesystem::temp_directory_path() / name;
    std::ofstream(p, std::ios::binary) << bytes;
    std::string msg = "accepted";
    try {
      loadGreyPng(p);
    } catch (const facet::Error& e) {
      msg = e.what();
    }
    std::filesystem::remove(p);
    return msg;
  };
  // Signature + IHDR of a 100000 x 100000 image, no data: refused before libpng allocates it.
  const std::string sig = "\x89PNG\r\n\x1a\n";
  const std::string ihdr = std::string("\0\0\0\x0dIHDR", 8);
  EXPECT_NE(fileError("huge.png", sig + ihdr + std::string("\0\x01\x86\xa0\0\x01\x86\xa0\x08\0\0\0\0", 13) + "crc!")
                .find("larger than facet reads"),
            std::string::npos);
  EXPECT_NE(fileError("deep.png", sig + ihdr + std::string("\0\0\x02\0\0\0\x02\0\x10\0\0\0\0", 13) + "crc!")
                .find("a 16-bit PNG"),
            std::string::npos);
  EXPECT_NE(fileError("text.png", "not an image at all").find("not a PNG file"), std::string::npos);
  EXPECT_NE(fileError("sig.png", sig).find("no IHDR chunk"), std::string::npos);

  DotPlate uncoded = plate;
  uncoded.code.clear();
  EXPECT_THROW(detectPlate(renderPlateImage(cam, {T}, plate), uncoded), facet::Error);

  auto plateError = [](const DotPlate& p) {
    try {
      validatePlate(p);
    } catch (const facet::Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  DotPlate bad = plate;
  bad.code[3] = "OO.X.....";
  EXPECT_NE(plateError(bad).find("code row 3 'OO.X.....' must be 9 characters"), std::string::npos) << plateError(bad);
  bad = plate;
  bad.code.pop_back();
  EXPECT_NE(plateError(bad).find("code has 6 rows, the plate 7"), std::string::npos);
  bad = plate;
  bad.marker_diameter_m = 0.03;
  EXPECT_NE(plateError(bad).find("must lie between"), std::string::npos);
}

TEST(PlateImage, PngRoundTripKeepsEveryGreyLevel) {
  GreyImage g;
  g.width = 16;
  g.height = 16;
  for (int k = 0; k < 256; ++k) g.pixels.push_back(static_cast<std::uint8_t>(k));
  const std::string path = (std::filesystem::temp_directory_path() / "facet_grey_roundtrip.png").string();
  saveGreyPng(g, path);
  const GreyImage back = loadGreyPng(path);
  EXPECT_EQ(back.width, 16);
  EXPECT_EQ(back.pixels, g.pixels);
  std::filesystem::remove(path);
}

TEST(PlateImage, ImageFolderToObservationsAndRefusals) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "facet_plate_views";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const HandEyeObservations& obs = truth();
  std::ofstream joints(dir / "joints.txt");
  joints << "# three poses, the last one's image shows no plate, the fourth is an empty file\n";
  for (int v = 0; v < 4; ++v) {
    const std::string name = fmt::format("p{}", v);
    if (v < 2) {
      const HandEyeView& view = obs.views[static_cast<std::size_t>(v)];
      const Eigen::Isometry3d T_cam_plate =
          (forwardKinematics(obs.robot, view.q_rad) * obs.ground_truth->T_flange_cam).inverse() *
          obs.ground_truth->T_base_plate;
      saveGreyPng(renderPlateImage(obs.camera.left, {T_cam_plate}, obs.plate), dir / (name + ".png"));
    }
    if (v == 2) saveGreyPng(renderPlateImage(obs.camera.left, {}, obs.plate), dir / (name + ".png"));
    if (v == 3) std::ofstream(dir / (name + ".png"), std::ios::trunc);
    joints << name;
    for (Eigen::Index i = 0; i < obs.views[static_cast<std::size_t>(v)].q_rad.size(); ++i)
      joints << " " << fmt::format("{:.17g}", obs.views[static_cast<std::size_t>(v)].q_rad[i]);
    joints << "   # pose " << v << "\n";
  }
  joints.close();
  const std::vector<ImageView> views = loadImageViews(dir, dir / "joints.txt");
  ASSERT_EQ(views.size(), 4u);
  EXPECT_TRUE(views[0].right.empty());

  try {
    observationsFromImages(views, obs);
    ADD_FAILURE() << "two poses of four were calibrated from";
  } catch (const facet::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("2 of 4 poses, at least 3 needed"), std::string::npos) << msg;
    EXPECT_NE(msg.find("p2.png (left): no plate"), std::string::npos) << msg;
    EXPECT_NE(msg.find("p3.png (left): unreadable"), std::string::npos) << msg;
  }
  ImageViewsParams two;
  two.min_views = 2;
  const ImageObservations io = observationsFromImages(views, obs, two);
  ASSERT_EQ(io.observations.views.size(), 2u);
  EXPECT_EQ(io.view_names, (std::vector<std::string>{"p0", "p1"}));
  ASSERT_EQ(io.images.size(), 4u);
  EXPECT_TRUE(io.images[0].used);
  EXPECT_EQ(io.images[2].detection.rejection, PlateRejection::kNoPlate);
  EXPECT_FALSE(io.images[3].error.empty());
  EXPECT_FALSE(io.images[3].used);

  auto refusal = [&](const std::string& text) {
    std::ofstream(dir / "bad.txt") << text;
    try {
      loadImageViews(dir, dir / "bad.txt");
    } catch (const facet::Error& e) {
      EXPECT_EQ(e.code(), facet::ErrorCode::kInvalidFile);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal("p0 0 0.1 x 0 0 0 0\n").find("line 1: 'x' is not a joint angle"), std::string::npos);
  EXPECT_NE(refusal("p0 0 0 0 0 0 0 0\np0 0 0 0 0 0 0 0\n").find("line 2: pose 'p0' given twice"), std::string::npos);
  EXPECT_NE(refusal("nothing 0 0 0 0 0 0 0\n").find("pose 'nothing' has no image"), std::string::npos);
  EXPECT_NE(refusal("p0\n").find("pose 'p0' has no joint angles"), std::string::npos);
  EXPECT_NE(refusal("# only a comment\n").find("no poses in the file"), std::string::npos);
  fs::remove_all(dir);
}

TEST(PlateImage, ReprojectionThroughTheCalibratedChain) {
  HandEyeObservations obs = truth();
  HandEyeResult r;
  r.T_flange_cam = obs.ground_truth->T_flange_cam;
  r.T_base_plate = obs.ground_truth->T_base_plate;
  // Noise-free dots at the true chain: zero; X shifted by 1 mm: clearly not.
  EXPECT_LT(reprojectionRmsPx(obs, r, 0, false), 1e-6);
  EXPECT_LT(reprojectionRmsPx(obs, r, 0, true), 1e-6);
  r.T_flange_cam.translation().x() += 0.001;
  EXPECT_GT(reprojectionRmsPx(obs, r, 0, false), 0.3);
  obs.views[0].dots_right_px.clear();
  EXPECT_TRUE(std::isnan(reprojectionRmsPx(obs, r, 0, true)));
}

// Real camera images without a plate (the APC shelf's 15 colour frames and the tote's two): the
// detector must find none. A false plate would feed wrong dots into the hand-eye.
TEST(PlateImage, RealImagesWithoutAPlateFindNone) {
  namespace fs = std::filesystem;
  const fs::path real = fs::path(FACET_SHARED_DATA_DIR) / "real";
  FACET_SKIP_WITHOUT_DATA(real / "apc_shelf" / "frame-000000.color.png");
  std::vector<fs::path> files;
  for (int k = 0; k < 15; ++k) files.push_back(real / "apc_shelf" / fmt::format("frame-{:06d}.color.png", k));
  files.push_back(real / "tote_suction" / "full.color.png");
  files.push_back(real / "tote_suction" / "empty.color.png");
  const DotPlate plate;
  int blobs = 0;
  for (const fs::path& f : files) {
    FACET_SKIP_WITHOUT_DATA(f);
    const PlateDetection d = detectPlate(loadGreyPng(f), plate);
    EXPECT_FALSE(d.ok()) << f.filename().string() << ": a plate was found in an image without one";
    EXPECT_FALSE(d.message.empty());
    blobs += d.num_blobs;
    fmt::print("{}: {} ({} blobs)\n", f.filename().string(), d.message, d.num_blobs);
  }
  EXPECT_GT(blobs, 0) << "the real images gave the detector nothing to reject";
}
