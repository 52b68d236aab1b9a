// The classification overlay (change::writeOverlayPng): patches outlined, set colours inside, a legend.
// Projections are built by hand, so each pixel's face is known; the PNG is read back with libpng.
#include <gtest/gtest.h>
#include <fmt/format.h>
#include <png.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <vector>

#include "facet/change/change.hpp"
#include "facet/core/error.hpp"

namespace facet::change {
namespace {

using brep::FaceId;

constexpr int kWidth = 320;
constexpr int kHeight = 240;
constexpr float kDepth_m = 1.0f;  // one depth everywhere: no shading, so colours are the set colours

struct Rect {
  int x0, y0, x1, y1;  // [x0, x1) x [y0, y1), pixels
};

struct Patch {
  FaceId id;
  Rect rect;
};

// A projection showing each patch's face at kDepth_m, measurable; face_pixels follows `patches` order.
scene::Projection projection(const std::vector<Patch>& patches) {
  scene::Projection p;
  p.width = kWidth;
  p.height = kHeight;
  const auto n = static_cast<std::size_t>(kWidth) * static_cast<std::size_t>(kHeight);
  p.face_id.assign(n, brep::kNoFace);
  p.depth_m.assign(n, std::numeric_limits<float>::infinity());
  p.flags.assign(n, 0);
  for (const auto& patch : patches) {
    std::uint32_t count = 0;
    for (int j = patch.rect.y0; j < patch.rect.y1; ++j) {
      for (int i = patch.rect.x0; i < patch.rect.x1; ++i) {
        const std::size_t k = p.index(i, j);
        p.face_id[k] = patch.id;
        p.depth_m[k] = kDepth_m;
        p.flags[k] = scene::kMeasurable;
        ++count;
      }
    }
    p.face_pixels.push_back(count);
  }
  return p;
}

using Pixel = std::array<int, 3>;

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  Pixel at(int i, int j) const {
    const std::size_t k =
        3 * (static_cast<std::size_t>(j) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i));
    return {rgb[k], rgb[k + 1], rgb[k + 2]};
  }
};

Image readPng(const std::filesystem::path& path) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&png, path.c_str()) == 0) {
    ADD_FAILURE() << path << ": " << png.message;
    return {};
  }
  png.format = PNG_FORMAT_RGB;
  Image image{static_cast<int>(png.width), static_cast<int>(png.height), {}};
  image.rgb.resize(3 * static_cast<std::size_t>(png.width) * static_cast<std::size_t>(png.height));
  if (png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr) == 0) {
    ADD_FAILURE() << path << ": " << png.message;
    return {};
  }
  return image;
}

bool dark(const Pixel& p) { return p[0] < 50 && p[1] < 50 && p[2] < 50; }
bool green(const Pixel& p) { return p[1] > 150 && p[0] < 90 && p[2] < 90; }
bool blue(const Pixel& p) { return p[2] > 200 && p[0] < 90 && p[1] < 130; }
bool red(const Pixel& p) { return p[0] > 200 && p[1] < 90 && p[2] < 90; }
bool grey(const Pixel& p) { return p[0] > 80 && p[0] < 150 && p[0] == p[1] && p[1] == p[2]; }
bool light(const Pixel& p) { return p[0] > 200 && p[1] > 200 && p[2] > 200; }

// Scene, all in the bottom-right so the top-left corner is free for the legend:
//   world  4 occluded   x 190..310, y  80..110
//   current 1 added | world 1 validated | world 2 validated     y 110..170
//   current 5 added | world 3 removed                           y 170..220
//   x 140..190        x 190..250          x 250..310
// Current face 1 shares its ID with world face 1 next to it: still two patches.
struct Scene {
  ChangeSet changes;
  scene::Projection world, current;
};

Scene scene() {
  Scene s;
  s.world = projection(
      {{1, {190, 110, 250, 170}}, {2, {250, 110, 310, 170}}, {3, {190, 170, 310, 220}}, {4, {190, 80, 310, 110}}});
  s.current = projection({{1, {140, 110, 190, 170}}, {5, {140, 170, 190, 220}}});
  s.changes.added = {1, 5};
  s.changes.validated = {2, 1};  // unsorted on purpose: the overlay must not rely on the order
  s.changes.removed = {3};
  s.changes.occluded = {4};
  return s;
}

class OverlayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / fmt::format("facet_test_overlay_{}", ::getpid());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  Image write(const Scene& s, const std::string& name) {
    const auto path = dir_ / name;
    writeOverlayPng(s.changes, s.world, s.current, path);
    return readPng(path);
  }

  std::filesystem::path dir_;
};

TEST_F(OverlayTest, KeepsTheProjectionSize) {
  const Image image = write(scene(), "size.png");
  EXPECT_EQ(image.width, kWidth);
  EXPECT_EQ(image.height, kHeight);
}

TEST_F(OverlayTest, InteriorPixelsShowTheSetColour) {
  const Image image = write(scene(), "interior.png");
  ASSERT_EQ(image.width, kWidth);
  EXPECT_TRUE(green(image.at(220, 140))) << "validated world face 1";
  EXPECT_TRUE(green(image.at(280, 140))) << "validated world face 2";
  EXPECT_TRUE(red(image.at(250, 195))) << "removed world face 3";
  EXPECT_TRUE(grey(image.at(250, 95))) << "occluded world face 4";
  EXPECT_TRUE(blue(image.at(165, 140))) << "added current face 1";
  EXPECT_TRUE(blue(image.at(165, 195))) << "added current face 5";
  EXPECT_EQ(image.at(300, 10), (Pixel{0, 0, 0})) << "no surface stays black";
}

TEST_F(OverlayTest, BoundariesBetweenFacesOfOneSetAreDark) {
  const Image image = write(scene(), "boundary.png");
  ASSERT_EQ(image.width, kWidth);
  // Validated world faces 1 | 2 side by side (a vertical boundary at x = 249 | 250): both sides dark.
  for (int j = 115; j < 165; j += 10) {
    EXPECT_TRUE(dark(image.at(249, j))) << "x 249, y " << j;
    EXPECT_TRUE(dark(image.at(250, j))) << "x 250, y " << j;
    EXPECT_TRUE(green(image.at(247, j)) && green(image.at(252, j))) << "line is thin, y " << j;
  }
  // Added current faces 1 over 5 (a horizontal boundary at y = 169 | 170).
  for (int i = 145; i < 185; i += 10) {
    EXPECT_TRUE(dark(image.at(i, 169))) << "x " << i << ", y 169";
    EXPECT_TRUE(dark(image.at(i, 170))) << "x " << i << ", y 170";
    EXPECT_TRUE(blue(image.at(i, 167)) && blue(image.at(i, 172))) << "line is thin, x " << i;
  }
}

TEST_F(OverlayTest, CurrentAndWorldFacesOfOneIdAreOutlinedApart) {
  const Image image = write(scene(), "current_world.png");
  ASSERT_EQ(image.width, kWidth);
  // Current face 1 (added) at x < 190 meets world face 1 (validated) at x >= 190.
  EXPECT_TRUE(dark(image.at(189, 140)));
  EXPECT_TRUE(dark(image.at(190, 140)));
  // A patch's silhouette against no surface is outlined too.
  EXPECT_TRUE(dark(image.at(309, 140)));
  EXPECT_TRUE(dark(image.at(140, 140)));
}

TEST_F(OverlayTest, LegendShowsTheFourSwatchesOnASolidBox) {
  const Image image = write(scene(), "legend.png");
  ASSERT_EQ(image.width, kWidth);
  // Top-left corner, where the scene has no surface: the legend box is the only thing drawn there.
  const Rect legend{0, 0, 130, 80};
  // Pixels whose 3 x 3 neighbourhood is all `is`: a filled area, not an anti-aliased glyph edge.
  auto count = [&](const std::function<bool(const Pixel&)>& is) {
    int n = 0;
    for (int j = legend.y0 + 1; j + 1 < legend.y1; ++j) {
      for (int i = legend.x0 + 1; i + 1 < legend.x1; ++i) {
        bool all = true;
        for (int dj = -1; dj <= 1; ++dj) {
          for (int di = -1; di <= 1; ++di) all = all && is(image.at(i + di, j + dj));
        }
        n += all ? 1 : 0;
      }
    }
    return n;
  };
  int text_pixels = 0;
  for (int j = legend.y0; j < legend.y1; ++j) {
    for (int i = legend.x0; i < legend.x1; ++i) text_pixels += dark(image.at(i, j)) ? 1 : 0;
  }
  EXPECT_GT(count(light), 500) << "solid background box";
  EXPECT_GT(text_pixels, 50) << "text";
  EXPECT_GT(count(blue), 4) << "added swatch";
  EXPECT_GT(count(green), 4) << "validated swatch";
  EXPECT_GT(count(red), 4) << "removed swatch";
  EXPECT_GT(count(grey), 4) << "occluded swatch";
}

TEST_F(OverlayTest, LegendPrintsTheCounts) {
  Scene s = scene();
  const Image before = write(s, "counts_before.png");
  // An ID that is in no projection changes a count and nothing else: only the legend may change.
  s.changes.removed.push_back(99);
  const Image after = write(s, "counts_after.png");
  ASSERT_EQ(before.width, kWidth);
  ASSERT_EQ(after.width, kWidth);
  int changed_in_legend = 0, changed_elsewhere = 0;
  for (int j = 0; j < kHeight; ++j) {
    for (int i = 0; i < kWidth; ++i) {
      if (before.at(i, j) == after.at(i, j)) continue;
      (i < 130 && j < 80 ? changed_in_legend : changed_elsewhere) += 1;
    }
  }
  EXPECT_GT(changed_in_legend, 0) << "\"removed 1\" became \"removed 2\"";
  EXPECT_EQ(changed_elsewhere, 0);
}

TEST_F(OverlayTest, RejectsProjectionsOfDifferentSizes) {
  Scene s = scene();
  s.current.width = kWidth / 2;
  EXPECT_THROW(writeOverlayPng(s.changes, s.world, s.current, dir_ / "bad.png"), Error);
}

}  // namespace
}  // namespace facet::change
