#pragma once
// Scenes and camera poses shared by the projection tests and benchmarks.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "facet/brep/shapes.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::testing {

using sensor::lookAt;

/// A random table scene: boxes and prisms on a 1 m × 0.8 m table, no overlaps (grid cells).
inline brep::BRep randomScene(std::uint32_t seed, int objects) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<brep::shapes::TableObject> list;
  const int cols = 6, rows = 4;
  std::vector<int> cells(cols * rows);
  for (int i = 0; i < cols * rows; ++i) cells[static_cast<std::size_t>(i)] = i;
  std::shuffle(cells.begin(), cells.end(), rng);
  for (int k = 0; k < std::min(objects, cols * rows); ++k) {
    const int c = cells[static_cast<std::size_t>(k)];
    const double x = -0.5 + (c % cols + 0.5) * (1.0 / cols);
    const double y = -0.4 + (c / cols + 0.5) * (0.8 / rows);
    brep::Polygon2 fp;
    switch (k % 3) {
      case 0: fp.outer = brep::shapes::rectangle(0.05 + 0.07 * u(rng), 0.05 + 0.07 * u(rng)); break;
      case 1: fp.outer = brep::shapes::regularPolygon(5 + static_cast<int>(u(rng) * 8), 0.03 + 0.03 * u(rng)); break;
      default: fp.outer = brep::shapes::lShape(0.12, 0.1, 0.04); break;
    }
    list.push_back({fp, 0.03 + 0.15 * u(rng), x, y, u(rng) * 3.0, std::nullopt});
  }
  return brep::BRep::build(brep::shapes::tableScene(1.0, 0.8, list));
}

}  // namespace facet::testing

namespace facet::testing {

/// About `faces_wanted` faces: a square grid of boxes (5 faces each) on a 1 m × 1 m table.
inline brep::BRep boxGridScene(int faces_wanted, double shift_m = 0.0) {
  const int boxes = std::max(1, (faces_wanted - 1) / 5);
  const int n = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(boxes))));
  const double pitch = 0.9 / n;
  std::vector<brep::shapes::TableObject> objects;
  for (int k = 0; k < boxes; ++k) {
    const int i = k % n, j = k / n;
    objects.push_back({brep::Polygon2{brep::shapes::rectangle(0.55 * pitch, 0.45 * pitch), {}},
                       0.02 + 0.01 * ((i * 7 + j * 3) % 6), -0.45 + (i + 0.5) * pitch + shift_m,
                       -0.45 + (j + 0.5) * pitch, 0.2 * ((i + j) % 4), std::nullopt});
  }
  return brep::BRep::build(brep::shapes::tableScene(1.0, 1.0, objects));
}

}  // namespace facet::testing
