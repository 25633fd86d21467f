// PoseEstimator: the view database, and Estimate's stages in order (coarse hypotheses from the
// views, re-ranked by the frame, refined by ICP, judged, polished, turned, decided). The stages'
// pieces are in the files core/perception/pose_internal.h lists.
#include "core/perception/pose_estimation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

#include <tbb/parallel_for.h>
#include <Eigen/Eigenvalues>

#include "core/depth_sensor.h"
#include "core/error.h"
#include "core/perception/pose_internal.h"

namespace binpick::core {

using Eigen::Vector3d;
using Eigen::Vector3f;
using internal::Described;
using internal::Explanation;
using internal::kDistinctHypotheses;
using internal::kDistinctPoses;
using internal::kIcpFineStage;
using internal::kIcpStages;
using internal::PoseModel;
using internal::TurnAbout;
using internal::View;

void PoseEstimationConfig::Validate() const {
  BINPICK_THROW_UNLESS(
      sphere_subdivisions >= 0 && sphere_subdivisions <= 4,
      "pose estimation sphere_subdivisions " << sphere_subdivisions << " must be in [0, 4]");
  BINPICK_THROW_UNLESS(view_distance > 0.1 && view_distance < 3, "pose estimation view_distance "
                                                                     << view_distance
                                                                     << " must be in (0.1, 3) m");
  BINPICK_THROW_UNLESS(voxel > 0 && voxel < 0.02,
                       "pose estimation voxel " << voxel << " must be in (0, 0.02) m");
  BINPICK_THROW_UNLESS(normal_radius > voxel, "pose estimation normal_radius "
                                                  << normal_radius << " must exceed voxel "
                                                  << voxel);
  BINPICK_THROW_UNLESS(cvfh_angle > 0 && cvfh_angle < 1.6,
                       "pose estimation cvfh_angle " << cvfh_angle << " must be in (0, 1.6) rad");
  BINPICK_THROW_UNLESS(cvfh_cluster_tolerance > 0, "pose estimation cvfh_cluster_tolerance "
                                                       << cvfh_cluster_tolerance << " must be > 0");
  BINPICK_THROW_UNLESS(nearest_views >= 1,
                       "pose estimation nearest_views " << nearest_views << " must be >= 1");
  BINPICK_THROW_UNLESS(refined >= 1, "pose estimation refined " << refined << " must be >= 1");
  BINPICK_THROW_UNLESS(icp_iterations >= 1,
                       "pose estimation icp_iterations " << icp_iterations << " must be >= 1");
  BINPICK_THROW_UNLESS(model_points >= 100,
                       "pose estimation model_points " << model_points << " must be >= 100");
  BINPICK_THROW_UNLESS(max_error > 0, "pose estimation max_error " << max_error << " must be > 0");
  BINPICK_THROW_UNLESS(explain_tolerance > 0,
                       "pose estimation explain_tolerance " << explain_tolerance << " must be > 0");
  for (const auto& [name, value] : {std::pair<const char*, int>{"frame_ranked", frame_ranked},
                                    {"frame_refined", frame_refined},
                                    {"frame_nearest_views", frame_nearest_views}}) {
    BINPICK_THROW_UNLESS(value >= 1, "pose estimation " << name << " " << value << " must be >= 1");
  }
  for (const auto& [name, value] : {std::pair<const char*, int>{"scene_rounds", scene_rounds},
                                    {"flipped", flipped},
                                    {"frame_winner_turns", frame_winner_turns},
                                    {"frame_planes", frame_planes},
                                    {"frame_polished", frame_polished}}) {
    BINPICK_THROW_UNLESS(value >= 0, "pose estimation " << name << " " << value << " must be >= 0");
  }
  if (container_W) {
    BINPICK_THROW_UNLESS((container_W->hi.array() > container_W->lo.array()).all(),
                         "pose estimation container_W is empty");
  }
  BINPICK_THROW_UNLESS(pair_fraction > 0,
                       "pose estimation pair_fraction " << pair_fraction << " must be > 0");
  BINPICK_THROW_UNLESS(container_margin >= 0,
                       "pose estimation container_margin " << container_margin << " must be >= 0");
  BINPICK_THROW_UNLESS(
      frame_min_inliers >= 0 && frame_min_inliers <= 1,
      "pose estimation frame_min_inliers " << frame_min_inliers << " must be in [0, 1]");
  BINPICK_THROW_UNLESS(
      frame_max_violations >= 0 && frame_max_violations <= 1,
      "pose estimation frame_max_violations " << frame_max_violations << " must be in [0, 1]");
}

std::vector<Vector3d> TessellatedSphere(int subdivisions) {
  BINPICK_THROW_UNLESS(subdivisions >= 0 && subdivisions <= 6,
                       "TessellatedSphere subdivisions " << subdivisions << " must be in [0, 6]");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                             {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                             {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (Vector3d& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const Eigen::Vector3i& tri : f) {
      const int ab = midpoint(tri[0], tri[1]);
      const int bc = midpoint(tri[1], tri[2]);
      const int ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = std::move(next);
  }
  return v;
}

namespace {

// A coarse pose of the part in C, and its score (lower is better).
struct Hypothesis {
  double score;
  int view;  // the database view it came from (-1: a model face or band laid on)
  Pose X_CO;
};

// A refined pose, judged by the frame (by_frame) or by its segment.
struct Judged {
  double cost;  // lower is better
  Pose X_OC;
  int view;
  Explanation ex;         // by_frame
  double violations = 0;  // without by_frame
  double outside = 0;     // PoseModel::Outside
};

// The judged poses, of which the impossible ones (outside the container) are not chosen while
// a possible one exists.
struct JudgedPoses {
  std::vector<Judged> all;
  double container_margin = 0;
  bool any_possible = false;

  void Update() {
    any_possible = std::any_of(all.begin(), all.end(),
                               [&](const Judged& j) { return j.outside <= container_margin; });
  }
  bool Excluded(const Judged& j) const { return any_possible && j.outside > container_margin; }
  // the first judged pose from `first` on with the least cost that is not excluded (or none:
  // all.size())
  size_t BestFrom(size_t first) const {
    size_t best_i = all.size();
    for (size_t i = first; i < all.size(); ++i) {
      if (!Excluded(all[i]) && (best_i == all.size() || all[i].cost < all[best_i].cost)) best_i = i;
    }
    return best_i;
  }
};

// One call of PoseEstimator::Estimate: its stages, sharing the segment (in C), the frame and
// the model.
class SegmentEstimation {
 public:
  SegmentEstimation(const PoseModel& model, std::span<const View> views,
                    std::span<const Vector3f> points_W, const Pose& X_WC, const DepthImage* frame,
                    Described scene)
      : m_(model),
        cfg_(model.config),
        views_(views),
        points_W_(points_W),
        X_WC_(X_WC),
        X_CW_(X_WC.inverse().cast<float>()),
        frame_(frame),
        by_frame_(frame != nullptr && model.config.frame_ranking),
        scene_(std::move(scene)),
        scene_C_(scene_.points),
        score_C_(internal::EvenlySpread(scene_C_, cfg_.score_points)),
        icp_C_(internal::EvenlySpread(scene_C_, cfg_.icp_points)) {}
  // scene_C_ refers to the object's own scene_: a copy would refer to the original's
  SegmentEstimation(const SegmentEstimation&) = delete;
  SegmentEstimation& operator=(const SegmentEstimation&) = delete;

  // The coarse hypotheses, best first: each view near the segment in CVFH space at each CRH roll
  // peak and at its principal axes' rolls, each also turned half a turn about the segment's
  // principal axes; scored by the clipped mean squared distance of the segment's points to the
  // model. Empty when none.
  std::vector<Hypothesis> Hypotheses() const;
  // With frame ranking: the best hypotheses ranked again by the frame, with the model's faces
  // and bands laid onto the segment ranked alongside.
  void RankByFrame(std::vector<Hypothesis>& hypotheses) const;
  // The best hypotheses that differ from each other (kDistinctHypotheses), at most `refined`.
  std::vector<size_t> ChooseDistinct(const std::vector<Hypothesis>& hypotheses) const;
  // The chosen hypotheses after ICP on the segment, and with frame ranking the best of them
  // also turned half a turn about each of the part's axes and aligned again.
  std::vector<std::pair<Pose, int>> Starts(const std::vector<Hypothesis>& hypotheses,
                                           const std::vector<size_t>& chosen) const;
  // A start aligned again to the frame and ranked by it (by_frame), or judged by its segment.
  Judged Judge(const Pose& X_OC_start, int view) const;
  // With frame ranking: the best few judged poses, distinct, polished.
  void PolishBest(JudgedPoses& judged) const;
  // With frame ranking: rounds of turning the winner over, each turn kept when it wins.
  void TurnWinner(JudgedPoses& judged) const;
  // The estimate: the judged pose of least cost, its error norm and gates, ambiguous when
  // another distinct pose costs about as much; the pixels it explains into `pixels`.
  PoseEstimate Decide(JudgedPoses& judged, int hypotheses, std::vector<int>* pixels) const;

  bool by_frame() const { return by_frame_; }

 private:
  double Score(const Pose& X_CO) const;
  void Polish(Judged& j) const;
  double FrameCost(const Pose& X_CO, double tolerance_scale) const {
    return -internal::Explain(m_.mesh, m_.bounds, cfg_, *frame_, X_WC_ * X_CO, tolerance_scale)
                .Score(cfg_.through_weight);
  }

  const PoseModel& m_;
  const PoseEstimationConfig& cfg_;
  std::span<const View> views_;
  std::span<const Vector3f> points_W_;
  const Pose X_WC_;
  const Eigen::Isometry3f X_CW_;
  const DepthImage* frame_;
  const bool by_frame_;
  const Described scene_;
  const std::vector<Vector3f>& scene_C_;  // the segment's points (downsampled), in C
  const std::vector<Vector3f> score_C_;   // those that score hypotheses
  const std::vector<Vector3f> icp_C_;     // those that ICP aligns
};

double SegmentEstimation::Score(const Pose& X_CO) const {
  // (clipped at 10 mm: a point off the model's grid needs no exact distance)
  constexpr float kClip2 = 0.01f * 0.01f;
  if (!X_CO.matrix().allFinite()) return std::numeric_limits<double>::infinity();
  const Eigen::Isometry3f X_OC = X_CO.inverse().cast<float>();
  double s = 0;
  for (const Vector3f& p : score_C_) s += std::min(m_.Nearest(X_OC * p, false).second, kClip2);
  return s / static_cast<double>(score_C_.size());
}

std::vector<Hypothesis> SegmentEstimation::Hypotheses() const {
  // the nearest views in CVFH space (the smallest distance over pairs of cluster descriptors)
  std::vector<std::pair<float, int>> ranked;
  for (size_t v = 0; v < views_.size(); ++v) {
    float best = std::numeric_limits<float>::max();
    for (const auto& a : scene_.cvfh) {
      for (const auto& b : views_[v].described.cvfh) best = std::min(best, internal::L1(a, b));
    }
    ranked.emplace_back(best, static_cast<int>(v));
  }
  const size_t k = std::min<size_t>(
      ranked.size(),
      static_cast<size_t>(by_frame_ ? cfg_.frame_nearest_views : cfg_.nearest_views));
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(k), ranked.end());

  std::vector<Hypothesis> hypotheses;
  const Vector3f& centroid = scene_.centroid;
  const double scene_axis = internal::PrincipalAngle(scene_.points, Pose::Identity(), centroid);
  const std::array<double, internal::kRollBins> scene_roll =
      internal::RollHistogram(scene_.normals, Pose::Identity(), centroid);
  for (size_t r = 0; r < k; ++r) {
    const View& view = views_[static_cast<size_t>(ranked[r].second)];
    // the camera roll (CRH): the view's roll histogram, turned onto the scene's ray, correlated
    // with the scene's; each strong peak is a roll
    const Pose R_align = internal::AlignDirections(view.described.centroid, centroid);
    const std::array<double, internal::kRollBins> view_roll =
        internal::RollHistogram(view.described.normals, R_align, centroid);
    for (const double phi : internal::RollPeaks(scene_roll, view_roll)) {
      Pose T = internal::RollAbout(centroid, phi) * R_align;
      T.translation() = (centroid.cast<double>() - T * view.described.centroid.cast<double>());
      const Pose X_CO = T * view.X_CO;
      hypotheses.push_back({Score(X_CO), ranked[r].second, X_CO});
    }
    // a roll from the segments' principal axes too (both ways): CRH has nothing to go on where
    // the visible surface is one plane facing the camera
    const double view_axis = internal::PrincipalAngle(view.described.points, R_align, centroid);
    for (const double phi : {scene_axis - view_axis, scene_axis - view_axis + M_PI}) {
      Pose T = internal::RollAbout(centroid, phi) * R_align;  // about the camera's origin
      T.translation() = (centroid - (T * view.described.centroid.cast<double>()).cast<float>())
                            .cast<double>();  // then the centroids coincide
      const Pose X_CO = T * view.X_CO;
      hypotheses.push_back({Score(X_CO), ranked[r].second, X_CO});
    }
  }
  if (hypotheses.empty()) return hypotheses;
  // each hypothesis turned half a turn about each of the segment's principal axes (through its
  // centroid): partial views of flat parts fit such turns almost as well, and ICP does not
  // leave that basin, so they are scored alongside
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const Vector3d c = centroid.cast<double>();
  for (const Vector3f& p : scene_C_)
    cov += (p.cast<double>() - c) * (p.cast<double>() - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const size_t n = hypotheses.size();
  for (int axis = 0; axis < 3; ++axis) {
    const Pose turn = TurnAbout(eig.eigenvectors().col(axis), M_PI, c);
    for (size_t h = 0; h < n; ++h) {
      const Pose X_CO = turn * hypotheses[h].X_CO;
      hypotheses.push_back({Score(X_CO), hypotheses[h].view, X_CO});
    }
  }
  std::stable_sort(hypotheses.begin(), hypotheses.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; });
  return hypotheses;
}

void SegmentEstimation::RankByFrame(std::vector<Hypothesis>& hypotheses) const {
  // the best by the segment's points ranked again by the frame: coarse poses, so with twice
  // the tolerances
  constexpr double kCoarse = 2.0;
  hypotheses.resize(std::min(hypotheses.size(), static_cast<size_t>(cfg_.frame_ranked)));
  for (Hypothesis& h : hypotheses) {
    if (!std::isfinite(h.score)) continue;
    h.score = FrameCost(h.X_CO, kCoarse);
  }
  // and, when the segment is one plane, the model's planar faces laid onto it: each face the
  // segment fits on, both ways round along its major axis, centred on the segment and slid
  // to either end of the face where the segment is shorter than it (a face seen partly, its
  // part occluded or cut off by the segmentation)
  std::vector<Pose> placed = m_.PlaceFaces(scene_C_);
  // and onto the segment's planes, when it is not one
  for (const std::vector<Vector3f>& plane :
       m_.Planes(scene_C_, scene_.normals, cfg_.frame_planes)) {
    for (const Pose& X_CO : m_.PlaceFaces(plane)) placed.push_back(X_CO);
  }
  for (const Pose& X_CO : m_.PlaceBands(scene_C_, scene_.normals)) placed.push_back(X_CO);
  for (const Pose& X_CO : placed) hypotheses.push_back({FrameCost(X_CO, kCoarse), -1, X_CO});
  std::stable_sort(hypotheses.begin(), hypotheses.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; });
}

std::vector<size_t> SegmentEstimation::ChooseDistinct(
    const std::vector<Hypothesis>& hypotheses) const {
  const auto limit = static_cast<size_t>(by_frame_ ? cfg_.frame_refined : cfg_.refined);
  std::vector<size_t> chosen;
  for (size_t h = 0; h < hypotheses.size() && chosen.size() < limit; ++h) {
    if (!std::isfinite(hypotheses[h].score)) break;
    bool distinct = true;
    for (const size_t c : chosen) {
      const PoseError d = ComparePoses(hypotheses[h].X_CO, hypotheses[c].X_CO, PartSymmetry{});
      if (!kDistinctHypotheses.Apart(d.rotation, d.translation)) distinct = false;
    }
    if (distinct) chosen.push_back(h);
  }
  return chosen;
}

std::vector<std::pair<Pose, int>> SegmentEstimation::Starts(
    const std::vector<Hypothesis>& hypotheses, const std::vector<size_t>& chosen) const {
  // ICP, point to point, in the model frame: the scene's points moved onto the model surface,
  // one stage per correspondence distance. (Point to plane diverges where the visible surface
  // is a single plane.)
  std::vector<std::pair<Pose, int>> starts;  // X_OC, view
  for (const size_t h : chosen) {
    starts.emplace_back(m_.Align(hypotheses[h].X_CO.inverse(), icp_C_, kIcpStages),
                        hypotheses[h].view);
  }
  if (!by_frame_) return starts;
  // the best of them also turned half a turn about each of the part's own axes and aligned
  // again. A face seen alone fits several faces of the part; only the whole frame can tell
  // which (the rest of the part, seen across a depth step)
  std::vector<std::pair<double, size_t>> by_fit;
  for (size_t i = 0; i < starts.size(); ++i) {
    by_fit.emplace_back(m_.Fit(score_C_, starts[i].first.cast<float>()).first, i);
  }
  std::sort(by_fit.begin(), by_fit.end());
  const size_t n = std::min<size_t>(by_fit.size(), static_cast<size_t>(cfg_.flipped));
  const Vector3d part_centre = 0.5 * (m_.bounds.lo + m_.bounds.hi);
  for (size_t f = 0; f < n; ++f) {
    const auto [X_OC, view] = starts[by_fit[f].second];
    // the segment's centroid in O stays where it is (its points stay on the face of the part
    // they were fitted to, turned), or the part's centre does (they move to another face)
    for (const Vector3d& centre : {Vector3d(X_OC * scene_.centroid.cast<double>()), part_centre}) {
      for (int axis = 0; axis < 3; ++axis) {
        // a part of revolution turned about its own axis is the same pose
        if (centre == part_centre && m_.OnSymmetryAxis(axis) &&
            (part_centre - cfg_.symmetry.point_O).cross(Vector3d::Unit(axis)).norm() < 1e-6) {
          continue;
        }
        const Pose flip = TurnAbout(Vector3d::Unit(axis), M_PI, centre);  // in O
        starts.emplace_back(m_.Align(flip * X_OC, icp_C_, kIcpStages), view);
      }
    }
  }
  return starts;
}

Judged SegmentEstimation::Judge(const Pose& X_OC_start, int view) const {
  constexpr double kSettled = 0.0001;  // [m], and that over 30 mm [rad]
  constexpr size_t kMinExplained = 30;
  Pose X_OC = X_OC_start;
  double cost = 0, violations = 0;
  Explanation ex;
  if (by_frame_) {
    // the scene's view of the pose: refined again on every point of the frame it explains
    // (a part seen in several segments, across a depth step, is fitted to all of them), then
    // ranked by the pixels it explains less those the camera sees through
    ex = internal::Explain(m_.mesh, m_.bounds, cfg_, *frame_, X_WC_ * X_OC.inverse());
    for (int round = 0; round < cfg_.scene_rounds && ex.points_W.size() >= kMinExplained; ++round) {
      std::vector<Vector3f> explained_C;
      explained_C.reserve(ex.points_W.size());
      for (const Vector3f& p : ex.points_W) explained_C.push_back(X_CW_ * p);
      const Pose before = X_OC;
      X_OC = m_.Align(X_OC, internal::EvenlySpread(explained_C, cfg_.icp_points), kIcpFineStage);
      ex = internal::Explain(m_.mesh, m_.bounds, cfg_, *frame_, X_WC_ * X_OC.inverse());
      // a round that moved the pose by less than kSettled explains the same pixels: another
      // would align it to the same points again
      const Pose moved = before.inverse() * X_OC;
      if (moved.translation().norm() < kSettled &&
          Eigen::AngleAxisd(moved.linear()).angle() < kSettled / 0.03) {
        break;
      }
    }
    cost = -ex.Score(cfg_.through_weight);
  } else {
    // the segment's fit, and with a frame its visibility (the model's pixels seen through)
    const double error = m_.Fit(scene_C_, X_OC.cast<float>()).first;
    if (frame_ != nullptr)
      violations = internal::Violations(m_.mesh, cfg_, *frame_, X_WC_ * X_OC.inverse(), points_W_);
    cost = error + cfg_.visibility_weight * violations;
  }
  return Judged{cost, X_OC, view, std::move(ex), violations, m_.Outside(X_WC_ * X_OC.inverse())};
}

void SegmentEstimation::Polish(Judged& j) const {
  const Pose X_WO = m_.Polish(*frame_, X_WC_ * j.X_OC.inverse());
  j.X_OC = X_WO.inverse() * X_WC_;
  j.ex = internal::Explain(m_.mesh, m_.bounds, cfg_, *frame_, X_WO);
  j.cost = -j.ex.Score(cfg_.through_weight);
  j.outside = m_.Outside(X_WO);
}

void SegmentEstimation::PolishBest(JudgedPoses& judged) const {
  // the best few, distinct, polished: moved by small steps while that raises the frame's
  // smooth score (ICP aligns the explained points, not the pixels at the part's edges, which
  // tell a face from its neighbour)
  std::vector<size_t> order(judged.all.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return judged.all[a].cost < judged.all[b].cost; });
  std::vector<size_t> polished;
  for (const size_t i : order) {
    if (static_cast<int>(polished.size()) >= cfg_.frame_polished) break;
    if (judged.Excluded(judged.all[i])) continue;
    bool distinct = true;
    for (const size_t j : polished) {
      const PoseError d =
          ComparePoses(judged.all[i].X_OC.inverse(), judged.all[j].X_OC.inverse(), cfg_.symmetry);
      if (!kDistinctPoses.Apart(d.rotation, d.translation)) distinct = false;
    }
    if (!distinct) continue;
    polished.push_back(i);
    Polish(judged.all[i]);
  }
}

void SegmentEstimation::TurnWinner(JudgedPoses& judged) const {
  // the winner turned half a turn about each of the part's axes through the point midway
  // through the part under the segment's centroid, each aligned to the segment and judged
  // by the frame. A face seen alone fits the far face of the plate it belongs to, turned, as
  // well as it fits the near one; the frame beyond the segment (the rest of the part, seen
  // across a depth step, or seen through) tells them apart. The starts' turns are about the
  // segment's centroid (on the face itself) and the part's centre, not through the plate.
  // A turn that explains the frame better is polished and is the winner of the next round.
  for (int round = 0; round < cfg_.frame_winner_turns; ++round) {
    const size_t best_i = judged.BestFrom(0);
    if (best_i == judged.all.size()) break;
    const Pose X_OC = judged.all[best_i].X_OC;
    const int view = judged.all[best_i].view;
    const double to_beat = judged.all[best_i].cost;
    const std::optional<Vector3d> centre = m_.MidPointUnder(X_OC.cast<float>() * scene_.centroid);
    if (!centre) break;
    const size_t first = judged.all.size();
    for (int axis = 0; axis < 3; ++axis) {
      if (m_.OnSymmetryAxis(axis)) continue;  // such a turn changes nothing
      const Pose flip = TurnAbout(Vector3d::Unit(axis), M_PI, *centre);  // in O
      judged.all.push_back(Judge(m_.Align(flip * X_OC, icp_C_, kIcpStages), view));
    }
    judged.Update();
    const size_t turned = judged.BestFrom(first);
    if (turned == judged.all.size() || judged.all[turned].cost >= to_beat) break;
    Polish(judged.all[turned]);
    judged.Update();
  }
}

PoseEstimate SegmentEstimation::Decide(JudgedPoses& judged, int hypotheses,
                                       std::vector<int>* pixels) const {
  PoseEstimate best;
  best.error = std::numeric_limits<double>::infinity();
  best.hypotheses = hypotheses;
  double best_cost = std::numeric_limits<double>::infinity();
  struct Refined {
    double cost;  // lower is better
    Pose X_WO;
  };
  std::vector<Refined> refined;
  Explanation best_explained;
  for (Judged& j : judged.all) {
    if (judged.Excluded(j)) continue;
    // the error norm over every point of the segment
    const auto [error, inlier_fraction] = m_.Fit(scene_C_, j.X_OC.cast<float>());
    const Pose X_WO = X_WC_ * j.X_OC.inverse();
    double violations = j.violations, explained = 0;
    if (by_frame_) {
      violations = j.ex.Violations();
      explained =
          j.ex.footprint > 0 ? j.ex.pixels.size() / static_cast<double>(j.ex.footprint) : 0.0;
    }
    refined.push_back({j.cost, X_WO});
    if (j.cost < best_cost) {
      best_cost = j.cost;
      best.error = error;
      best.violations = violations;
      best.explained = explained;
      best.explained_pixels = static_cast<int>(j.ex.pixels.size());
      best.through_pixels = j.ex.through;
      best.inlier_fraction = inlier_fraction;
      best.view = j.view;
      best.X_WO = X_WO;
      best.outside = j.outside;
      best_explained = std::move(j.ex);
    }
  }
  // ambiguous: another refined pose, distinct modulo the part's symmetry, explains the points
  // about as well (a flat face seen alone fits a half turn of the part, for instance)
  const double margin =
      by_frame_ ? cfg_.ambiguity_fraction * static_cast<double>(best_explained.pixels.size())
                : cfg_.ambiguity_margin;
  for (const auto& [cost, X_WO] : refined) {
    const PoseError d = ComparePoses(X_WO, best.X_WO, cfg_.symmetry);
    if (kDistinctPoses.Apart(d.rotation, d.translation) && cost - best_cost < margin) {
      best.ambiguous = true;
    }
  }
  best.accepted = m_.Accepts(best, by_frame_);
  if (pixels != nullptr) *pixels = std::move(best_explained.pixels);
  return best;
}

}  // namespace

PoseEstimator::PoseEstimator(const TriangleMesh& mesh_O, const PoseEstimationConfig& config) {
  config.Validate();
  BINPICK_THROW_UNLESS(!mesh_O.faces.empty(), "PoseEstimator: the mesh has no faces");
  mesh_O.Validate();
  impl_ = std::make_unique<Impl>(mesh_O, config);
  Impl& m = *impl_;

  // the views: an exact (noise-free, 1 mm quantised) sensor looking at the part's centre
  const Vector3d centre = 0.5 * (m.bounds.lo + m.bounds.hi);
  DepthSensorModel sensor;
  sensor.camera.width = 200;
  sensor.camera.height = 200;
  sensor.camera.cx = 99.5;
  sensor.camera.cy = 99.5;
  const PlacedMesh placed{&m.mesh, Pose::Identity(), 0};
  const std::vector<Vector3d> directions = TessellatedSphere(config.sphere_subdivisions);
  std::vector<std::optional<View>> views(directions.size());
  tbb::parallel_for(size_t{0}, directions.size(), [&](size_t i) {
    const Vector3d& dir = directions[i];
    const Vector3d z = -dir;
    const Vector3d helper = std::abs(z.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
    const Vector3d x = helper.cross(z).normalized();
    const Vector3d y = z.cross(x);
    Pose X_OC = Pose::Identity();
    X_OC.linear().col(0) = x;
    X_OC.linear().col(1) = y;
    X_OC.linear().col(2) = z;
    X_OC.translation() = centre + config.view_distance * dir;
    const DepthFrame frame = RenderDepth(sensor, X_OC, {&placed, 1}, nullptr);
    const std::vector<Vector3f> points_O = DepthImageToCloud(frame.image);
    const Pose X_CO = X_OC.inverse();
    if (std::optional<Described> d = internal::Describe(points_O, X_CO.cast<float>(), config)) {
      views[i] = View{X_CO, std::move(*d)};
    }
  });
  for (auto& v : views) {
    if (v) m.views.push_back(std::move(*v));
  }
  BINPICK_THROW_UNLESS(!m.views.empty(), "PoseEstimator: no view of the part gave a descriptor");
}

PoseEstimator::PoseEstimator(const PoseEstimator& built, const PoseEstimationConfig& config) {
  config.Validate();
  const char* differing = internal::DatabaseSettingDiffering(config, built.config());
  BINPICK_THROW_UNLESS(differing == nullptr, "PoseEstimator: config."
                                                 << differing
                                                 << " differs from the estimator whose views are"
                                                    " copied");
  impl_ = std::make_unique<Impl>(*built.impl_, config);
}

PoseEstimator::~PoseEstimator() = default;

const PoseEstimationConfig& PoseEstimator::config() const { return impl_->config; }

int PoseEstimator::num_views() const { return static_cast<int>(impl_->views.size()); }

std::optional<PoseEstimate> PoseEstimator::Estimate(std::span<const Vector3f> points_W,
                                                    const Pose& X_WC,
                                                    const DepthImage* frame) const {
  return Estimate(points_W, X_WC, frame, nullptr);
}

std::optional<PoseEstimate> PoseEstimator::Estimate(std::span<const Vector3f> points_W,
                                                    const Pose& X_WC, const DepthImage* frame,
                                                    std::vector<int>* pixels) const {
  const Impl& m = *impl_;
  std::optional<Described> scene =
      internal::Describe(points_W, X_WC.inverse().cast<float>(), m.config);
  if (!scene) return std::nullopt;
  const SegmentEstimation run(m, m.views, points_W, X_WC, frame, std::move(*scene));
  std::vector<Hypothesis> hypotheses = run.Hypotheses();
  if (hypotheses.empty()) return std::nullopt;
  if (run.by_frame()) run.RankByFrame(hypotheses);
  const std::vector<size_t> chosen = run.ChooseDistinct(hypotheses);
  JudgedPoses judged;
  judged.container_margin = m.config.container_margin;
  for (const auto& [X_OC_start, view] : run.Starts(hypotheses, chosen)) {
    judged.all.push_back(run.Judge(X_OC_start, view));
  }
  judged.Update();
  if (run.by_frame() && m.config.frame_polished > 0) run.PolishBest(judged);
  judged.Update();  // polishing may have moved a pose out
  if (run.by_frame()) run.TurnWinner(judged);
  return run.Decide(judged, static_cast<int>(hypotheses.size()), pixels);
}

PoseEstimate PoseEstimator::Evaluate(std::span<const Vector3f> points_W, const Pose& X_WO,
                                     const DepthImage* frame) const {
  return Evaluate(points_W, X_WO, frame, nullptr);
}

PoseEstimate PoseEstimator::Evaluate(std::span<const Vector3f> points_W, const Pose& X_WO,
                                     const DepthImage* frame, std::vector<int>* pixels) const {
  const Impl& m = *impl_;
  PoseEstimate e;
  e.X_WO = X_WO;
  if (points_W.empty()) return e;
  std::tie(e.error, e.inlier_fraction) = m.Fit(points_W, X_WO.inverse().cast<float>());
  if (frame != nullptr) {
    Explanation ex = internal::Explain(m.mesh, m.bounds, m.config, *frame, X_WO);
    if (m.config.frame_ranking) {
      e.violations = ex.Violations();
    } else {
      e.violations = internal::Violations(m.mesh, m.config, *frame, X_WO, points_W);
    }
    e.explained = ex.footprint > 0 ? ex.pixels.size() / static_cast<double>(ex.footprint) : 0.0;
    e.explained_pixels = static_cast<int>(ex.pixels.size());
    e.through_pixels = ex.through;
    if (pixels != nullptr) *pixels = std::move(ex.pixels);
  }
  e.outside = m.Outside(X_WO);
  e.accepted = m.PassesAllButInliers(e, m.config.frame_ranking);  // (no violations without a frame)
  return e;
}

PoseEstimate PoseEstimator::Track(std::span<const Vector3f> points_W, const Pose& X_WO,
                                  const DepthImage& frame, std::vector<int>* pixels) const {
  const Impl& m = *impl_;
  const Pose& X_WC = frame.X_WC;
  const Eigen::Isometry3f X_CW = X_WC.inverse().cast<float>();
  std::vector<Vector3f> points_C;
  points_C.reserve(points_W.size());
  for (const Vector3f& p : points_W) points_C.push_back(X_CW * p);
  // ICP on the segment from the earlier pose, both stages (a part the pick moved by up to a
  // centimetre comes back within the coarse stage's correspondences)
  Pose X_OC = m.Align(X_WO.inverse() * X_WC, internal::EvenlySpread(points_C, m.config.icp_points),
                      kIcpStages);
  PoseEstimate e;
  if (m.config.frame_ranking) {
    // as Estimate's last stages: aligned to every point of the frame it explains, polished
    internal::Explanation ex =
        internal::Explain(m.mesh, m.bounds, m.config, frame, X_WC * X_OC.inverse());
    for (int round = 0; round < m.config.scene_rounds && ex.points_W.size() >= 30; ++round) {
      std::vector<Vector3f> explained_C;
      explained_C.reserve(ex.points_W.size());
      for (const Vector3f& p : ex.points_W) explained_C.push_back(X_CW * p);
      X_OC = m.Align(X_OC, internal::EvenlySpread(explained_C, m.config.icp_points), kIcpFineStage);
      ex = internal::Explain(m.mesh, m.bounds, m.config, frame, X_WC * X_OC.inverse());
    }
    const Pose polished = m.config.frame_polished > 0 ? m.Polish(frame, X_WC * X_OC.inverse())
                                                      : Pose(X_WC * X_OC.inverse());
    e = Evaluate(points_W, polished, &frame, pixels);
  } else {
    e = Evaluate(points_W, X_WC * X_OC.inverse(), &frame, pixels);
  }
  e.accepted = m.Accepts(e, m.config.frame_ranking);
  return e;
}

}  // namespace binpick::core
