// The turn of a curved body that is no surface of revolution (a mug: its handle), which the
// reconstruction does not decide and the view's measured depth may.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "recog/internal.hpp"

namespace facet::recog::detail {
namespace {

// Per turn, the depth is read at 2 kTurnFine + 1 turns within its step, then in 1° steps within
// kFineDeg of the best; a sample counts as measured within kTurnTol_m; a turn kTurnMargin samples
// short of the best (on the 4 mm grid of Model::turn_points, about 0.8 cm² of handle) is ruled out.
constexpr int kTurnFine = 2, kFineDeg = 5;
constexpr double kTurnTol_m = 0.005;
constexpr double kTurnMargin = 5.0;

// The most support of the view's depth (depthSupport) over turns of t by up to half a spin step
// either way, and the angle of the turn there: the middle of the angles within one sample of the most
// (a handle's face seen face-on is measured over a few degrees of turn).
std::pair<double, double> turnSupport(const Candidate& t, const RecognizerParams& params, const ViewEvidence& view) {
  const Eigen::Vector3d axis = t.T.linear().col(2), p = t.T * *t.model->spin_point;
  auto at = [&](double angle) {
    Candidate s;
    s.model = t.model;
    s.T = turned(t.T, p, axis, angle);
    return depthSupport(s, params, view, kTurnTol_m);
  };
  const double step = std::numbers::pi / kSpinSteps / kTurnFine, degree = std::numbers::pi / 180.0;
  double coarse = 0.0, most = at(0.0);
  for (int k = -kTurnFine; k <= kTurnFine; ++k) {
    if (k == 0) continue;
    if (const double s = at(k * step); s > most) {
      most = s;
      coarse = k * step;
    }
  }
  std::array<double, 2 * kFineDeg + 1> fine{};
  for (int k = -kFineDeg; k <= kFineDeg; ++k) {
    fine[static_cast<std::size_t>(k + kFineDeg)] = at(coarse + k * degree);
    most = std::max(most, fine[static_cast<std::size_t>(k + kFineDeg)]);
  }
  double sum = 0.0;
  int n = 0;
  for (int k = -kFineDeg; k <= kFineDeg; ++k) {
    if (fine[static_cast<std::size_t>(k + kFineDeg)] < most - 1.0) continue;
    sum += coarse + k * degree;
    ++n;
  }
  return {most, n > 0 ? sum / n : coarse};
}

}  // namespace

Eigen::Isometry3d turned(const Eigen::Isometry3d& T, const Eigen::Vector3d& p, const Eigen::Vector3d& axis,
                         double angle) {
  return Eigen::Translation3d(p) * Eigen::AngleAxisd(angle, axis) * Eigen::Translation3d(-p) * T;
}

Eigen::Isometry3d keepTurn(const Model& m, const Eigen::Isometry3d& before, const Eigen::Isometry3d& after) {
  const Eigen::Matrix3d rel = before.linear().transpose() * after.linear();
  const double twist = std::atan2(rel(1, 0) - rel(0, 1), rel(0, 0) + rel(1, 1));
  return turned(after, after * *m.spin_point, after.linear().col(2), -twist);
}

bool undecidedPoses(const Model& m, double wa, const Eigen::Isometry3d& Ta, double wb, const Eigen::Isometry3d& Tb) {
  if (std::min(wa, wb) < kUndecidedShare * std::max(wa, wb)) return false;
  const PoseError e = poseError(Ta, Tb, m.symmetries, m.reference);
  return e.translation_m >= 0.01 || e.rotation_rad >= 6.0 * std::numbers::pi / 180.0;
}

TurnChoice chooseTurn(const std::vector<Candidate>& turns, const RecognizerParams& params, const ViewEvidence* view) {
  const Model& m = *turns.front().model;
  std::vector<double> support(turns.size(), 0.0);
  std::vector<Eigen::Isometry3d> at(turns.size());
  for (std::size_t k = 0; k < turns.size(); ++k) {
    at[k] = turns[k].T;
    if (!withDepth(view)) continue;
    const auto [most, angle] = turnSupport(turns[k], params, *view);
    support[k] = most;
    at[k] = turned(turns[k].T, turns[k].T * *m.spin_point, turns[k].T.linear().col(2), angle);
  }
  const double most = *std::max_element(support.begin(), support.end());
  std::vector<std::size_t> left;
  for (std::size_t k = 0; k < turns.size(); ++k) {
    if (support[k] >= most - kTurnMargin) left.push_back(k);
  }
  TurnChoice choice;
  choice.best = *std::max_element(left.begin(), left.end(),
                                  [&](std::size_t x, std::size_t y) { return turns[x].weight < turns[y].weight; });
  choice.undecided = std::any_of(left.begin(), left.end(), [&](std::size_t k) {
    return k != choice.best && undecidedPoses(m, turns[k].weight, at[k], turns[choice.best].weight, at[choice.best]);
  });
  if (!choice.undecided) {
    const double heaviest = turns[choice.best].weight;
    for (const std::size_t k : left) {
      if (turns[k].weight >= kUndecidedShare * heaviest && support[k] > support[choice.best]) choice.best = k;
    }
  }
  choice.at = at[choice.best];
  return choice;
}

}  // namespace facet::recog::detail
