// View-to-world registration: a consensus over plane correspondences, then robust Gauss-Newton of
// the camera pose (see the header for the method and the refusal rule).
#include "facet/registration/registration.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "facet/brep/geometry.hpp"
#include "facet/core/error.hpp"
#include "facet/core/fault.hpp"
#include "facet/sensor/camera.hpp"

namespace facet::registration {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// Points sampled per current face (a grid in its plane; thin faces fall back to triangle centroids).
constexpr int kSamplesPerFace = 16;
// Three normals span space well enough for a hypothesis when |det| reaches this (0.3 ≈ the third
// normal at 17° from the plane of the other two, for perpendicular ones).
constexpr double kMinIndependence = 0.3;
// A current face weighs in the fit by its area, in units of this area (its points' count, roughly):
// the table, measured by tens of thousands of points, is not outvoted by the top of a low object
// that a wide first gate associates with it.
constexpr double kUnitWeightArea_m2 = 0.0025;
// A hypothesis beyond the bound refuses the view when it lays this many times the area of the best
// one within the bound onto the world, and at least kRefuseAreaMin_m2 more.
constexpr double kRefuseSupportRatio = 2.0;
constexpr double kRefuseAreaMin_m2 = 0.01;
// A current face is matched when this share of its samples lie on a world face after the fit.
constexpr double kMatchedSampleShare = 0.5;
// Draws per wanted hypothesis before the consensus gives up (triples that are not independent).
constexpr int kDrawsPerHypothesis = 4;
// The refinement starts at the best hypothesis within the bound only when it lays this much more of
// the view onto the world than the reported pose (and kStartAreaMin_m2 more): otherwise at the
// reported pose, so that one object that moved a little cannot pass for a pose error.
constexpr double kStartSupportRatio = 1.25;
constexpr double kStartAreaMin_m2 = 0.01;
// Distance at which a rotation step is weighed against the trust region (the working range's middle).
constexpr double kLeverArm_m = 0.8;

struct WorldFace {
  Eigen::Vector3d n;
  double d = 0;
  Eigen::AlignedBox3d box;
  brep::PlaneFrame frame;
  brep::Polygon2 polygon;
};

struct CurrentFace {
  Eigen::Vector3d n;  // world frame, at the reported pose
  Eigen::Vector3d centroid;
  double area = 0;
  double radius = 0;  // of the outer loop about the centroid
  double weight = 0;  // in the fit, over all its samples
  Eigen::AlignedBox3d box;
  std::vector<Eigen::Vector3d> samples_cam;  // camera frame
  std::vector<int> candidates;               // world faces it may lie on
};

// The face's outer loop in 3D (its plane frame's polygon, as brep::facePolygon gives it).
std::vector<Eigen::Vector3d> outerPoints(const brep::FacePolygon& fp) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(fp.polygon.outer.size());
  for (const auto& q : fp.polygon.outer) out.push_back(fp.frame.toWorld(q));
  return out;
}

Eigen::AlignedBox3d boxOf(const std::vector<Eigen::Vector3d>& points) {
  Eigen::AlignedBox3d box;
  for (const auto& p : points) box.extend(p);
  return box;
}

std::vector<Eigen::Vector2d> samplesIn(const brep::Polygon2& polygon, double area) {
  Eigen::AlignedBox2d box;
  for (const auto& q : polygon.outer) box.extend(q);
  const double step = std::sqrt(area / kSamplesPerFace);
  std::vector<Eigen::Vector2d> out;
  if (step > 0) {
    for (double y = box.min().y() + step / 2; y < box.max().y(); y += step) {
      for (double x = box.min().x() + step / 2; x < box.max().x(); x += step) {
        if (brep::contains(polygon, {x, y})) out.emplace_back(x, y);
      }
    }
  }
  if (out.size() < 3) {  // thin or odd faces: where the tessellator puts its triangles
    const brep::Triangulation tri = brep::triangulate(polygon);
    for (const auto& t : tri.triangles) out.push_back((tri.points[t[0]] + tri.points[t[1]] + tri.points[t[2]]) / 3.0);
  }
  return out;
}

double distanceToBox(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& p) {
  return (p - p.cwiseMax(box.min()).cwiseMin(box.max())).norm();
}

// The camera's motion under a world-frame transform T of the view: E with T * T_wc = T_wc * E.
Eigen::Isometry3d cameraMotion(const Eigen::Isometry3d& T_wc, const Eigen::Isometry3d& T) {
  return T_wc.inverse() * T * T_wc;
}

double angleOf(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

Vector6d logOf(const Eigen::Isometry3d& E) {
  const Eigen::AngleAxisd aa(E.linear());
  Vector6d xi;
  xi.head<3>() = aa.angle() * aa.axis();
  xi.tail<3>() = E.translation();
  return xi;
}

Eigen::Isometry3d expOf(const Vector6d& delta) {
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  const double angle = delta.head<3>().norm();
  if (angle > 0) E.linear() = Eigen::AngleAxisd(angle, delta.head<3>() / angle).toRotationMatrix();
  E.translation() = delta.tail<3>();
  return E;
}

class Registrar {
 public:
  Registrar(const brep::BRep& world, const brep::BRep& current, const Eigen::Isometry3d& T_wc,
            const RegistrationParams& p)
      : p_(p),
        T_wc_(T_wc),
        cos_search_(std::cos(p.search_angle_deg * kDeg)),
        cos_inlier_(std::cos(p.inlier_angle_deg * kDeg)) {
    for (std::size_t i = 0; i < world.faces().size(); ++i) {
      const brep::Face& f = world.faces()[i];
      if (f.area_m2 < p.min_face_area_m2 && !f.working_surface) continue;
      brep::FacePolygon fp = brep::facePolygon(world, static_cast<brep::Index>(i));
      const Eigen::AlignedBox3d box = boxOf(outerPoints(fp));
      world_.push_back({f.plane.normal, f.plane.offset_m, box, fp.frame, std::move(fp.polygon)});
    }
    const Eigen::Isometry3d T_cw = T_wc.inverse();
    for (std::size_t i = 0; i < current.faces().size(); ++i) {
      const brep::Face& f = current.faces()[i];
      if (f.area_m2 < p.min_face_area_m2) continue;
      CurrentFace c;
      c.n = f.plane.normal;
      c.centroid = f.centroid;
      c.area = f.area_m2;
      const brep::FacePolygon fp = brep::facePolygon(current, static_cast<brep::Index>(i));
      const std::vector<Eigen::Vector3d> outer = outerPoints(fp);
      c.box = boxOf(outer);
      for (const auto& q : outer) c.radius = std::max(c.radius, (q - f.centroid).norm());
      c.weight = f.area_m2 / kUnitWeightArea_m2;
      for (const auto& q : samplesIn(fp.polygon, f.area_m2)) c.samples_cam.push_back(T_cw * fp.frame.toWorld(q));
      Eigen::AlignedBox3d reach = c.box;  // how far the face may lie from its partner
      reach.min().array() -= p.search_distance_m;
      reach.max().array() += p.search_distance_m;
      for (int w = 0; w < static_cast<int>(world_.size()); ++w) {
        const WorldFace& wf = world_[w];
        if (c.n.dot(wf.n) < cos_search_) continue;
        if (std::abs(wf.n.dot(c.centroid) - wf.d) > p.search_distance_m) continue;
        if (!reach.intersects(wf.box)) continue;
        c.candidates.push_back(w);
      }
      current_area_ += c.area;
      current_.push_back(std::move(c));
    }
  }

  RegistrationResult run() {
    RegistrationResult r;
    r.used = true;
    r.current_faces = current_.size();
    r.current_area_m2 = current_area_;
    const Hypotheses h = consensus();
    r.hypotheses_scored = h.scored;
    r.reported_area_m2 = h.reported_area;
    if (h.beyond && h.beyond_area >= kRefuseSupportRatio * h.within_area &&
        h.beyond_area - h.within_area >= kRefuseAreaMin_m2) {
      const Eigen::Isometry3d E = cameraMotion(T_wc_, *h.beyond);
      r.refused = fmt::format(
          "the view fits the world model only after a camera correction of {:.1f} mm / {:.2f}° (bound {:.1f} mm / "
          "{:.2f}°): "
          "that correction lays {:.3f} m² of the view's {:.3f} m² of faces onto the world, the best within the bound "
          "{:.3f} m²",
          E.translation().norm() * 1e3, angleOf(E.linear()) / kDeg, p_.max_translation_m * 1e3, p_.max_rotation_deg,
          h.beyond_area, current_area_, h.within_area);
      r.translation_m = E.translation().norm();
      r.rotation_deg = angleOf(E.linear()) / kDeg;
      r.T_world_cam = T_wc_;
      return r;
    }
    const bool from_hypothesis =
        h.within_area >= kStartSupportRatio * h.reported_area && h.within_area - h.reported_area >= kStartAreaMin_m2;
    refine(from_hypothesis ? cameraMotion(T_wc_, h.within) : Eigen::Isometry3d::Identity(), from_hypothesis, r);
    return r;
  }

 private:
  struct Hypotheses {
    Eigen::Isometry3d within = Eigen::Isometry3d::Identity();  // best within the bound (world frame)
    double within_area = 0;
    std::optional<Eigen::Isometry3d> beyond;  // best beyond it, when better than within
    double beyond_area = 0;
    double reported_area = 0;
    int scored = 0;
  };

  bool withinBound(const Eigen::Isometry3d& E) const {
    return E.translation().norm() <= p_.max_translation_m && angleOf(E.linear()) <= p_.max_rotation_deg * kDeg;
  }

  // Area of current faces that T (world frame) lays onto a world face.
  double support(const Eigen::Isometry3d& T) const {
    double area = 0;
    for (const CurrentFace& c : current_) {
      const Eigen::Vector3d n = T.linear() * c.n;
      const Eigen::Vector3d x = T * c.centroid;
      for (int w : c.candidates) {
        const WorldFace& wf = world_[w];
        if (n.dot(wf.n) >= cos_inlier_ && std::abs(wf.n.dot(x) - wf.d) <= p_.inlier_distance_m &&
            distanceToBox(wf.box, x) <= c.radius) {
          area += c.area;
          break;
        }
      }
    }
    return area;
  }

  // The rigid transform laying three current planes onto three world planes, when the normals agree.
  std::optional<Eigen::Isometry3d> fromTriple(const std::array<std::pair<int, int>, 3>& t) const {
    Eigen::Matrix3d Nc, Nw, H = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) {
      Nc.col(k) = current_[t[k].first].n;
      Nw.col(k) = world_[t[k].second].n;
      H += Nc.col(k) * Nw.col(k).transpose();
    }
    if (std::abs(Nc.determinant()) < kMinIndependence || std::abs(Nw.determinant()) < kMinIndependence)
      return std::nullopt;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    S(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d R = svd.matrixV() * S * svd.matrixU().transpose();
    Eigen::Vector3d b;
    for (int k = 0; k < 3; ++k) {
      if ((R * Nc.col(k)).dot(Nw.col(k)) < cos_search_) return std::nullopt;
      b(k) = world_[t[k].second].d - Nw.col(k).dot(R * current_[t[k].first].centroid);
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = Nw.transpose().partialPivLu().solve(b);
    return T;
  }

  Hypotheses consensus() const {
    Hypotheses h;
    h.reported_area = h.within_area = support(Eigen::Isometry3d::Identity());
    h.scored = 1;
    std::vector<std::pair<int, int>> pairs;
    std::vector<double> weights;
    for (int c = 0; c < static_cast<int>(current_.size()); ++c) {
      for (int w : current_[c].candidates) {
        pairs.emplace_back(c, w);
        weights.push_back(current_[c].area / static_cast<double>(current_[c].candidates.size()));
      }
    }
    if (pairs.size() < 3) return h;
    std::mt19937_64 rng(p_.seed);
    std::discrete_distribution<std::size_t> draw(weights.begin(), weights.end());
    for (int attempt = 0; attempt < kDrawsPerHypothesis * p_.hypotheses && h.scored <= p_.hypotheses; ++attempt) {
      const std::array<std::pair<int, int>, 3> t{pairs[draw(rng)], pairs[draw(rng)], pairs[draw(rng)]};
      if (t[0].first == t[1].first || t[0].first == t[2].first || t[1].first == t[2].first) continue;
      const auto T = fromTriple(t);
      if (!T) continue;
      const double area = support(*T);
      ++h.scored;
      if (withinBound(cameraMotion(T_wc_, *T))) {
        if (area > h.within_area) {
          h.within_area = area;
          h.within = *T;
        }
      } else if (area > h.beyond_area) {
        h.beyond_area = area;
        h.beyond = *T;
      }
    }
    if (h.beyond_area <= h.within_area) h.beyond.reset();
    return h;
  }

  // One sample's world face: the candidate containing it that lies nearest along its normal.
  struct Match {
    int world = -1;
    double residual = 0;
  };
  Match associate(const CurrentFace& c, const Eigen::Vector3d& n_c, const Eigen::Vector3d& x, double gate,
                  double cos_angle) const {
    Match m;
    for (int w : c.candidates) {
      const WorldFace& wf = world_[w];
      if (n_c.dot(wf.n) < cos_angle) continue;
      const double r = wf.n.dot(x) - wf.d;
      if (std::abs(r) > gate || (m.world >= 0 && std::abs(r) >= std::abs(m.residual))) continue;
      if (!brep::contains(wf.polygon, wf.frame.toPlane(x))) continue;
      m = {w, r};
    }
    return m;
  }

  // One pass over the samples at camera motion E: the normal equations of the point-to-plane fit and
  // how much of the view lies on the world.
  struct Pass {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Vector6d g = Vector6d::Zero();
    double rms = 0;
    std::size_t matched_faces = 0;
    double matched_area = 0;
    double cost = 0;  // truncated least squares: each sample's squared distance, at most the gate's
  };
  Pass pass(const Eigen::Isometry3d& E, double gate) const {
    const double sigma_m = p_.plane_sigma_m;
    const double cos_fit = std::cos(2.0 * p_.inlier_angle_deg * kDeg);
    const Eigen::Isometry3d M = T_wc_ * E;
    const Eigen::Matrix3d R_cw_now = M.linear().transpose();
    const Eigen::Matrix3d to_now = M.linear() * T_wc_.linear().transpose();  // reported world → corrected world
    Pass out;
    double sum_w = 0, sum_wr2 = 0;
    for (const CurrentFace& c : current_) {
      const Eigen::Vector3d n_c = to_now * c.n;
      const double w_sample = c.weight / static_cast<double>(std::max<std::size_t>(1, c.samples_cam.size()));
      std::size_t on = 0;
      double on_weight = 0;
      for (const Eigen::Vector3d& pc : c.samples_cam) {
        const Match m = associate(c, n_c, M * pc, gate, cos_fit);
        if (m.world < 0) continue;
        ++on;
        const Eigen::Vector3d mv = R_cw_now * world_[m.world].n;
        Vector6d J;
        J.head<3>() = pc.cross(mv);
        J.tail<3>() = mv;
        // Cauchy: a sample 5 scales off weighs 4 %, so what changed barely pulls.
        const double u = m.residual / p_.robust_scale_m;
        const double robust = 1.0 / (1.0 + u * u);
        const double w = w_sample * robust / (sigma_m * sigma_m);
        out.H += w * J * J.transpose();
        out.g += w * J * m.residual;
        sum_w += w_sample * robust;
        sum_wr2 += w_sample * robust * m.residual * m.residual;
        out.cost += w_sample * std::min(m.residual * m.residual, gate * gate);
        on_weight += w_sample;
      }
      out.cost += (c.weight - on_weight) * gate * gate;  // a sample on no world face costs the gate
      if (!c.samples_cam.empty() &&
          static_cast<double>(on) >= kMatchedSampleShare * static_cast<double>(c.samples_cam.size())) {
        ++out.matched_faces;
        out.matched_area += c.area;
      }
    }
    out.rms = sum_w > 0 ? std::sqrt(sum_wr2 / sum_w) : 0.0;
    return out;
  }

  // From a hypothesis the view already lies on the world within the inlier gate; from the reported
  // pose it may be off by the prior's few millimetres and tenths of a degree, so the first steps
  // associate within a wider gate.
  void refine(Eigen::Isometry3d E, bool from_hypothesis, RegistrationResult& r) const {
    Vector6d prior;
    prior.head<3>().setConstant(1.0 / std::pow(p_.prior_rotation_deg * kDeg, 2));
    prior.tail<3>().setConstant(1.0 / std::pow(p_.prior_translation_m, 2));
    for (int it = 0; it < p_.iterations; ++it) {
      // Wide at first (the start may be a hypothesis from three noisy planes), the inlier gate from the third step.
      const double widen = from_hypothesis ? 1.0 : it < 2 ? 3.0 : it < 4 ? 2.0 : 1.0;
      const Pass now = pass(E, p_.inlier_distance_m * widen);
      r.iterations = it + 1;
      Eigen::Matrix<double, 6, 6> A = now.H;
      A.diagonal() += prior;
      Vector6d delta = A.ldlt().solve(-(now.g + prior.cwiseProduct(logOf(E))));
      // A step never goes further than the gate it was associated with (a trust region: a view whose
      // faces say little cannot jump onto a wrong alignment in one step).
      const double step_m = delta.tail<3>().norm() + delta.head<3>().norm() * kLeverArm_m;
      if (step_m > p_.inlier_distance_m) delta *= p_.inlier_distance_m / step_m;
      E = E * expOf(delta);
      if (it >= 2 && delta.head<3>().norm() < 1e-7 && delta.tail<3>().norm() < 1e-7) break;
    }
    const Pass fit = pass(E, p_.inlier_distance_m);
    const Pass reported = pass(Eigen::Isometry3d::Identity(), p_.inlier_distance_m);
    // Covariance with the fit's own scatter where it exceeds the assumed plane noise.
    const double scale = std::pow(std::max(fit.rms, p_.plane_sigma_m) / p_.plane_sigma_m, 2);
    const Eigen::Matrix<double, 6, 6> info = fit.H / scale;
    Eigen::Matrix<double, 6, 6> A = info;
    A.diagonal() += prior;
    r.sigma = A.inverse().diagonal().cwiseSqrt();
    const Vector6d s = prior.cwiseSqrt().cwiseInverse();  // prior σ
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(s.asDiagonal() * info * s.asDiagonal());
    r.constrained_axes = static_cast<int>((eig.eigenvalues().array() > 1.0).count());
    r.matched_faces = fit.matched_faces;
    r.matched_area_m2 = fit.matched_area;
    r.rms_m = fit.rms;
    r.translation_m = E.translation().norm();
    r.rotation_deg = angleOf(E.linear()) / kDeg;
    r.T_world_cam = T_wc_;
    if (!withinBound(E)) {
      // Far off and clearly better than the reported pose: the view does not fit where the robot says it
      // is. Not clearly better: the fit wandered off on faces that say little, and the reported pose stands.
      if (fit.matched_area >= kRefuseSupportRatio * reported.matched_area &&
          fit.matched_area - reported.matched_area >= kRefuseAreaMin_m2) {
        r.refused = fmt::format(
            "the view's fit to the world model needs a camera correction of {:.1f} mm / {:.2f}°, beyond "
            "the bound {:.1f} mm / {:.2f}° ({:.3f} m² of the view on the world there, {:.3f} m² at the reported pose)",
            r.translation_m * 1e3, r.rotation_deg, p_.max_translation_m * 1e3, p_.max_rotation_deg, fit.matched_area,
            reported.matched_area);
      } else {
        keepReported(reported, r);
      }
      return;
    }
    // Do no harm: a correction that fits the view worse than the reported pose (truncated least
    // squares at the inlier gate: distance of what lies on the world, the gate for what does not) is
    // not taken.
    if (fit.cost > reported.cost) {
      keepReported(reported, r);
      return;
    }
    r.T_world_cam = T_wc_ * E;
    r.correction = r.T_world_cam * T_wc_.inverse();
  }

  void keepReported(const Pass& reported, RegistrationResult& r) const {
    r.kept_reported = true;
    r.translation_m = r.rotation_deg = 0;
    r.matched_faces = reported.matched_faces;
    r.matched_area_m2 = reported.matched_area;
    r.rms_m = reported.rms;
    r.T_world_cam = T_wc_;
    r.correction = Eigen::Isometry3d::Identity();
  }

  const RegistrationParams& p_;
  Eigen::Isometry3d T_wc_;
  double cos_search_, cos_inlier_;
  std::vector<WorldFace> world_;
  std::vector<CurrentFace> current_;
  double current_area_ = 0;
};

}  // namespace

void RegistrationParams::check() const {
  const auto need = [](bool ok, const char* field, double value, const char* what) {
    if (!ok)
      throw Error(fmt::format("registration: '{}' must be {}, not {}", field, what, value),
                  ErrorCode::kInvalidArgument);
  };
  const auto positive = [&](const char* field, double v) {
    need(std::isfinite(v) && v > 0, field, v, "finite and positive");
  };
  positive("max_translation_m", max_translation_m);
  positive("prior_translation_m", prior_translation_m);
  positive("search_distance_m", search_distance_m);
  positive("inlier_distance_m", inlier_distance_m);
  positive("robust_scale_m", robust_scale_m);
  positive("plane_sigma_m", plane_sigma_m);
  for (const auto& [field, v] :
       {std::pair{"max_rotation_deg", max_rotation_deg}, std::pair{"prior_rotation_deg", prior_rotation_deg},
        std::pair{"search_angle_deg", search_angle_deg}, std::pair{"inlier_angle_deg", inlier_angle_deg}}) {
    need(std::isfinite(v) && v > 0 && v < 90, field, v, "in (0, 90) degrees");
  }
  need(std::isfinite(min_face_area_m2) && min_face_area_m2 >= 0, "min_face_area_m2", min_face_area_m2,
       "finite and not negative");
  need(hypotheses >= 0 && hypotheses <= 100000, "hypotheses", hypotheses, "in [0, 100000]");
  need(iterations >= 1 && iterations <= 1000, "iterations", iterations, "in [1, 1000]");
}

RegistrationResult registerView(const brep::BRep& world, const brep::BRep& current,
                                const Eigen::Isometry3d& T_world_cam, const RegistrationParams& params) {
  params.check();
  sensor::checkRigid(T_world_cam, "registration: T_world_cam");
  RegistrationResult r;
  r.T_world_cam = T_world_cam;
  if (!params.enabled) return r;
  if (fault::trip(fault::Site::kRegistration)) throw Error("registration: injected fault", ErrorCode::kDiverged);
  const auto t0 = std::chrono::steady_clock::now();
  r = Registrar(world, current, T_world_cam, params).run();
  r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace facet::registration
