#pragma once
/// @file
/// The stages of pose estimation (core/perception/pose_estimation.h), shared by its translation
/// units and by nothing else. PCL-free: the two files that use PCL (view_matching.cc for
/// normals and CVFH, pose_model.cc for the model's KD-tree) keep it inside.
///
///   view_matching.cc      the view database's descriptors, CRH rolls: coarse hypotheses
///   face_placement.cc     the model's planar faces and cylindrical bands laid onto a segment
///   frame_explanation.cc  how a pose accounts for the depth frame (explained, seen through)
///   pose_model.cc         the model's samples, their lookup grid, ICP, fit, polishing
///   pose_estimation.cc    PoseEstimator: the views, and Estimate's stages in order
///   segment_joining.cc    EstimateSegments: candidates, pairs, claims, committed in order
///
/// Frames: C camera, O part, W world. Units: metres, radians.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "core/byte_io.h"
#include "core/camera.h"
#include "core/geometry.h"
#include "core/perception/pose_estimation.h"

namespace binpick::core::internal {

/// A point counts as on the model when within this of its surface (inlier_fraction, the
/// deferred inlier gate of EstimateSegments) [m].
inline constexpr float kInlierRadius = 0.003f;
/// ICP from a coarse pose: two stages of correspondence distance [m], coarse then fine.
inline constexpr std::array<double, 2> kIcpStages = {0.01, 0.004};
/// ICP of a pose already fitted, to every point of the frame it explains [m].
inline constexpr std::array<double, 1> kIcpFineStage = {0.004};

/// How far apart two poses are to count as different.
struct Distinctness {
  double rotation;     ///< [rad]
  double translation;  ///< [m]
  /// Whether poses that differ by `d_rotation` [rad] and `d_translation` [m] are apart: by at
  /// least this much in rotation or in translation.
  bool Apart(double d_rotation, double d_translation) const {
    return d_rotation >= rotation || d_translation >= translation;
  }
};
/// Coarse hypotheses chosen for refinement are at least this far apart (before ICP, without
/// the symmetry: coarse poses cluster, and 10° keeps the refined few from being one basin).
inline constexpr Distinctness kDistinctHypotheses{10 * M_PI / 180, 0.005};
/// Refined poses that are polished, or that make an estimate ambiguous, are at least this far
/// apart (modulo the part's symmetry).
inline constexpr Distinctness kDistinctPoses{5 * M_PI / 180, 0.005};

/// The rigid motion that turns by `angle` [rad] about the axis along `direction` through
/// `centre` (both in the frame the motion acts in).
Pose TurnAbout(const Eigen::Vector3d& direction, double angle, const Eigen::Vector3d& centre);

/// About `n` of the points, evenly spread through their order (all of them when fewer).
std::vector<Eigen::Vector3f> EvenlySpread(const std::vector<Eigen::Vector3f>& points, int n);

// ---------------------------------------------------------------------------------------------
// view_matching.cc

/// What matching needs of one cloud (a rendered view or a scene segment), in the camera frame.
struct Described {
  std::vector<Eigen::Vector3f> points;                 ///< downsampled, each with a normal, in C
  std::vector<Eigen::Vector3f> normals;                ///< towards the camera at C's origin
  std::vector<std::array<float, 308>> cvfh;            ///< one per smooth cluster
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< in C
};

/// `points_W` moved into C by X_CW, downsampled (config.voxel), with normals (towards the camera
/// at the origin), CVFH. nullopt when too few points remain for a descriptor.
std::optional<Described> Describe(std::span<const Eigen::Vector3f> points_W,
                                  const Eigen::Isometry3f& X_CW,
                                  const PoseEstimationConfig& config);

/// The L1 distance of two CVFH descriptors.
float L1(const std::array<float, 308>& a, const std::array<float, 308>& b);

/// The rotation about the camera's origin taking direction `from` onto direction `to`.
Pose AlignDirections(const Eigen::Vector3f& from, const Eigen::Vector3f& to);

/// A rotation by `phi` about the ray through `centroid`: the centroid stays.
Pose RollAbout(const Eigen::Vector3f& centroid, double phi);

/// The angle of the points' principal axis (after X) in the plane perpendicular to the ray
/// through `centroid`, measured from a fixed in-plane reference [rad].
double PrincipalAngle(std::span<const Eigen::Vector3f> points, const Pose& X,
                      const Eigen::Vector3f& centroid);

/// Bins of the camera roll histogram.
inline constexpr int kRollBins = 90;

/// The camera roll histogram of Aldoma et al. (CRH): the normals (after X) projected onto the
/// plane perpendicular to the ray through `centroid`, binned by their angle from the reference
/// of PrincipalAngle, weighted by their in-plane length.
std::array<double, kRollBins> RollHistogram(std::span<const Eigen::Vector3f> normals, const Pose& X,
                                            const Eigen::Vector3f& centroid);

/// The rolls [rad] that carry `view` onto `scene`: the peaks of their circular correlation at
/// least 0.8 of the highest, at most 5, at least 5 bins apart.
std::vector<double> RollPeaks(const std::array<double, kRollBins>& scene,
                              const std::array<double, kRollBins>& view);

// ---------------------------------------------------------------------------------------------
// frame_explanation.cc

/// How the model at X_WO accounts for the frame: rendered into the pixels its bounding box
/// projects onto, each of its pixels is explained (the camera saw its surface, within
/// `explain_tolerance`), seen through (the camera saw more than see_through behind it: the part
/// cannot be there), or occluded / without a return (neutral).
struct Explanation {
  int footprint = 0;                      ///< pixels the model covers
  int through = 0;                        ///< of them, seen through
  std::vector<int> pixels;                ///< explained pixels (row-major index into the frame)
  std::vector<Eigen::Vector3f> points_W;  ///< their points
  /// The explained pixels weighted by 1 − (depth difference / tolerance)².
  double soft = 0;
  double Violations() const {
    return footprint > 0 ? through / static_cast<double>(footprint) : 1.0;
  }
  /// Explained pixels less the seen-through ones, weighted: what a pose is ranked by.
  double Score(double through_weight) const {
    return static_cast<double>(pixels.size()) - through_weight * through;
  }
  /// The same with the explained pixels weighted by how close they are: smooth in the pose.
  double SoftScore(double through_weight) const { return soft - through_weight * through; }
};

/// The Explanation of the frame by the model at X_WO, with the tolerances scaled by
/// `tolerance_scale`; without `collect` the explained pixels are counted (Score) but their
/// points are not kept.
Explanation Explain(const TriangleMesh& mesh, const Box& bounds_O, const PoseEstimationConfig& cfg,
                    const DepthImage& image, const Pose& X_WO, double tolerance_scale = 1.0,
                    bool collect = true);

/// The fraction of the model's pixels, rendered at X_WO into the segment's region of the
/// frame, where the camera saw more than see_through behind the model's surface.
double Violations(const TriangleMesh& mesh, const PoseEstimationConfig& cfg,
                  const DepthImage& image, const Pose& X_WO,
                  std::span<const Eigen::Vector3f> seen_W);

// ---------------------------------------------------------------------------------------------
// pose_model.cc, face_placement.cc

/// A planar face of the model (coplanar triangles of at least kMinFaceArea), in O: its
/// outward normal, its principal in-plane axes and the extent of its samples along them.
struct Face {
  Eigen::Vector3d normal, axis1, axis2, centre;  ///< centre: of the extents' box
  double extent1 = 0, extent2 = 0;               ///< [m], extent1 >= extent2
};

/// A cylindrical band of a part of revolution (PoseEstimationConfig::symmetry): its triangles
/// whose vertices all lie at one radius from the axis (within 0.1 mm), spanning [z_lo, z_hi]
/// along it from symmetry.point_O.
struct Band {
  double radius = 0, z_lo = 0, z_hi = 0;  ///< [m]
};

/// The part's model as estimation uses it: its surface samples with a lookup grid of the
/// nearest, its planar faces and cylindrical bands. Constant once built; safe to share between
/// threads.
class PoseModel {
 public:
  /// Samples the surface (config.model_points, seeded by config.seed), builds the grid, finds
  /// the faces and bands. The config is valid and the mesh not empty.
  PoseModel(const TriangleMesh& mesh_O, const PoseEstimationConfig& config);
  /// `built`'s samples, grid, faces and bands, copied, with `config`'s settings of estimation
  /// (those the model is made of equal built's).
  PoseModel(const PoseModel& built, const PoseEstimationConfig& config);
  /// The model Save wrote to `saved`, of mesh_O with `config`'s settings (those the model is
  /// made of equal the saved model's; the caller checks).
  /// @throws ModelFormatError when `saved` ends early or holds sizes that do not fit together.
  PoseModel(const TriangleMesh& mesh_O, const PoseEstimationConfig& config, ByteReader& saved);
  /// Writes the samples, grid, faces and bands (not the mesh or config).
  void Save(ByteWriter& out) const;
  ~PoseModel();
  PoseModel(const PoseModel&) = delete;
  PoseModel& operator=(const PoseModel&) = delete;

  // whether O's `axis` (0, 1, 2: x, y, z) is the part's symmetry axis
  bool OnSymmetryAxis(int axis) const {
    return config.symmetry.axis_O && std::abs(config.symmetry.axis_O->normalized()[axis]) > 0.999;
  }

  /// The point midway through the part under p_O: from the model sample nearest p_O, along its
  /// inward normal to where that ray leaves the part. A half turn through it about an axis
  /// across that normal maps the plate under p_O onto itself, its near face onto its far face.
  std::optional<Eigen::Vector3d> MidPointUnder(const Eigen::Vector3f& p_O) const;

  /// How far the model's vertices at X_WO reach outside the container [m]; 0 without one.
  double Outside(const Pose& X_WO) const;

  /// The RMS distance of the points (moved by X_OP into O) to the model surface [m], and the
  /// fraction of them within kInlierRadius of it.
  std::pair<double, double> Fit(std::span<const Eigen::Vector3f> points,
                                const Eigen::Isometry3f& X_OP) const;

  /// Point-to-point ICP of points_C (in C) onto the model samples from X_OC, at most
  /// `iterations` steps with correspondences within `distance` [m]; stops when a step moves
  /// less than 1 µm and 1 µrad, or has fewer than 6 correspondences.
  Pose Icp(Pose X_OC, std::span<const Eigen::Vector3f> points_C, double distance,
           int iterations) const;
  /// Icp through each of `stages` (correspondence distances) in turn, config.icp_iterations
  /// each.
  Pose Align(Pose X_OC, std::span<const Eigen::Vector3f> points_C,
             std::span<const double> stages) const;

  /// X_WO moved by steps of 1, 0.5 and 0.25 mm along O's axes and of those over 30 mm about
  /// them (through the bounding box's centre), each taken while it raises the frame's smooth
  /// score (Explanation::SoftScore): a pattern search, at most kPolishRounds rounds a step.
  Pose Polish(const DepthImage& frame, Pose X_WO) const;

  /// The gates an estimate is accepted by, but for frame ranking's inlier gate: the error
  /// norm, the bin, the pixels seen through (frame ranking's limit, or the segment's), not
  /// ambiguous.
  bool PassesAllButInliers(const PoseEstimate& e, bool by_frame) const {
    return e.error <= config.max_error && e.outside <= config.container_margin &&
           e.violations <= (by_frame ? config.frame_max_violations : config.max_violations) &&
           !e.ambiguous;
  }
  /// Whether an estimate (not claimed) is accepted: PassesAllButInliers and, with frame
  /// ranking, at least frame_min_inliers of the segment's points on the model.
  bool Accepts(const PoseEstimate& e, bool by_frame) const {
    return PassesAllButInliers(e, by_frame) &&
           (!by_frame || e.inlier_fraction >= config.frame_min_inliers);
  }

  /// The planes of points_C when they are not one: up to `planes` sets of points, largest
  /// first, each within kPlanar of one plane and with normals within kPlaneTurn of its normal
  /// (a bracket seen from its side shows its base and its upright), of at least kPlanePoints
  /// points and at most 90 % of them (else PlaceFaces takes the whole).
  std::vector<std::vector<Eigen::Vector3f>> Planes(const std::vector<Eigen::Vector3f>& points_C,
                                                   std::span<const Eigen::Vector3f> normals,
                                                   int planes) const;
  /// The poses X_CO that lay a model face onto the points (in C, seen by a camera at C's
  /// origin), when they are one plane (RMS off their plane at most kPlanar).
  std::vector<Pose> PlaceFaces(const std::vector<Eigen::Vector3f>& points_C) const;
  /// The poses X_CO that lay a band of the part onto the points (in C, with their normals
  /// towards the camera at C's origin), when they are a piece of a cylinder.
  std::vector<Pose> PlaceBands(const std::vector<Eigen::Vector3f>& points_C,
                               std::span<const Eigen::Vector3f> normals_C) const;

  /// The nearest model sample to p_O and its squared distance. Without `far`, a point off the
  /// grid (at least kGridMargin − kGridCell = 11 mm from every sample) gets none: {−1, ∞}, for
  /// callers that ignore or clip distances under that (a KD-tree query costs as much as a
  /// thousand lookups).
  std::pair<int, float> Nearest(const Eigen::Vector3f& p_O, bool far = true) const {
    const Eigen::Vector3f g = (p_O - grid_lo_) / kGridCell;
    const int x = static_cast<int>(std::floor(g.x())), y = static_cast<int>(std::floor(g.y())),
              z = static_cast<int>(std::floor(g.z()));
    if (x < 1 || y < 1 || z < 1 || x >= grid_n_.x() - 1 || y >= grid_n_.y() - 1 ||
        z >= grid_n_.z() - 1 || !p_O.allFinite()) {
      if (!far) return {-1, std::numeric_limits<float>::infinity()};
      return NearestByTree(p_O);
    }
    int best = -1;
    float best_d2 = std::numeric_limits<float>::infinity();
    const size_t cell = static_cast<size_t>((z * grid_n_.y() + y) * grid_n_.x() + x);
    const int32_t* k = near_.data() + near_begin_[cell];
    for (const int32_t* end = k + near_count_[cell]; k != end; ++k) {
      const float d2 = (samples[static_cast<size_t>(*k)] - p_O).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, best = *k;
    }
    return {best, best_d2};
  }
  /// The squared distance of p_O to the nearest model sample.
  float NearestSq(const Eigen::Vector3f& p_O) const { return Nearest(p_O).second; }

  const PoseEstimationConfig config;
  const TriangleMesh mesh;
  const Box bounds;                             ///< of the mesh, in O
  std::vector<Eigen::Vector3f> samples;         ///< of the model surface, area-weighted, in O
  std::vector<Eigen::Vector3f> sample_normals;  ///< the outward normal of each sample's face
  std::vector<Face> faces;
  std::vector<Band> bands;

  /// The lookup grid: over the model's bounding box and kGridMargin around it, each cell
  /// holding the sample nearest its centre; a query takes the nearest of the samples of its
  /// cell and the 26 around it, kept per cell without repeats (4.4 for the L-bracket, 4.8 for
  /// the shaft, on average). (PCL's KD-tree opens an OpenMP region per query, which cost 40 %
  /// of the estimation's time.) Outside the grid: the KD-tree.
  static constexpr float kGridCell = 0.001f;
  static constexpr float kGridMargin = 0.012f;
  static constexpr double kMinFaceArea = 1e-4;  ///< [m²]
  static constexpr int kPolishRounds = 8;

 private:
  struct Tree;  // the KD-tree of the samples (PCL), for queries off the grid
  std::pair<int, float> NearestByTree(const Eigen::Vector3f& p_O) const;
  void BuildGrid();
  void FindFaces();
  void FindBands();

  std::unique_ptr<Tree> tree_;
  Eigen::Vector3f grid_lo_ = Eigen::Vector3f::Zero();
  Eigen::Vector3i grid_n_ = Eigen::Vector3i::Zero();
  std::vector<int32_t> grid_;  // per cell (x fastest), the sample nearest its centre
  // per inner cell, its candidates near_[near_begin_ .. near_begin_ + near_count_)
  std::vector<uint32_t> near_begin_;
  std::vector<uint8_t> near_count_;
  std::vector<int32_t> near_;
};

// ---------------------------------------------------------------------------------------------
// view_database.cc

/// The first of the settings the view database and model are made of (sphere_subdivisions,
/// view_distance, voxel, normal_radius, cvfh_angle, cvfh_cluster_tolerance, model_points,
/// seed, symmetry) in which a and b differ; nullptr when they differ in none.
const char* DatabaseSettingDiffering(const PoseEstimationConfig& a, const PoseEstimationConfig& b);

/// FNV-1a (64 bits) of the mesh's vertices and faces.
uint64_t MeshDigest(const TriangleMesh& mesh);

/// One view of the database: the model in the view's camera frame, and its descriptors.
struct View {
  Pose X_CO;
  Described described;
};

// ---------------------------------------------------------------------------------------------
// prior_keeping.cc

/// Which pixels a pick changed between a PriorPerception's frame and the new one, and which
/// earlier segment each pixel was: what EstimateSegments asks to keep an earlier estimate.
class PriorMatch {
 public:
  /// `prior` is valid and of `frame`'s camera; both outlive this.
  PriorMatch(const PriorPerception& prior, const DepthImage& frame);
  /// The earlier candidate that a candidate of the new frame (a segment, or a pair of them) is.
  struct Match {
    size_t estimate;  ///< index into prior.estimates
    double changed;   ///< the fraction of the candidate's pixels that changed
  };
  /// Given the candidate's pixels (row-major indices into the frame): the earlier candidate (a
  /// segment, with the one it was joined with) with an estimate that shares the most of them,
  /// when the two share at least prior.min_overlap of each one's pixels; nullopt otherwise. A
  /// pair may be an earlier segment and a sliver the pick uncovered, and a segment may be an
  /// earlier pair's larger piece: the gates judge the earlier pose on it.
  std::optional<Match> Find(const std::vector<int>& pixels) const;
  /// Whether a pair candidate of two segments (their pixels) is two earlier segments that the
  /// earlier perception did not join: each shares at least prior.min_overlap of its pixels
  /// with an earlier segment and the earlier one with it, the two are distinct, and no earlier
  /// estimate joined them. Such a pair was judged not one part before.
  bool SeparateBefore(const std::vector<int>& first, const std::vector<int>& second) const;

 private:
  const PriorPerception& prior_;
  std::vector<uint8_t> changed_;        // per pixel of the frame, grown by prior.grow
  std::vector<int> label_;              // per pixel: the earlier segment it was, or -1
  std::vector<int> owner_;              // per earlier segment: the estimate it is part of, or -1
  std::vector<size_t> owner_pixels_;    // per earlier estimate: the pixels of its candidate
  std::vector<size_t> segment_pixels_;  // per earlier segment
  // The earlier segment that shares at least prior.min_overlap of the pixels, and of its own.
  std::optional<int> EarlierSegment(const std::vector<int>& pixels) const;
};

}  // namespace binpick::core::internal

namespace binpick::core {

struct PoseEstimator::Impl : internal::PoseModel {
  using internal::PoseModel::PoseModel;
  Impl(const Impl& built, const PoseEstimationConfig& settings)
      : internal::PoseModel(built, settings), views(built.views) {}
  std::vector<internal::View> views;
};

}  // namespace binpick::core
