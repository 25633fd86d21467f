#pragma once
/// @file
/// Pose estimation of one part per segment, as the paper does it (III, VI-A): a coarse pose by
/// CVFH (Clustered Viewpoint Feature Histogram) matched against a database of partial views of
/// the part model rendered over a tessellated sphere, the roll about the viewing direction by
/// CRH (Camera Roll Histogram) alignment, then ICP (point to point) against the model's surface.
/// Each estimate carries the error norm that gates it (the paper's threshold: 0.007 m). All of
/// it on PCL 1.13, inside the .cc files (their stages: core/perception/pose_internal.h); this
/// header is PCL-free.
///
/// Frames: W world, C camera (z along the optical axis, x right, y down), O the part's frame.
/// Units: metres, radians.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/geometry.h"
#include "core/perception/segmentation.h"
#include "core/pose_error.h"

namespace binpick::core {

/// Parameters of the view database and of matching. The defaults are the ones measured in
/// docs/performance.md.
struct PoseEstimationConfig {
  /// Views from the vertices of an icosahedron subdivided this many times (0: 12 views, 1: 42,
  /// 2: 162, 3: 642).
  int sphere_subdivisions = 2;
  double view_distance = 0.55;   ///< camera to part centre when rendering views [m]
  double voxel = 0.002;          ///< voxel-grid leaf of views and segments [m]
  double normal_radius = 0.005;  ///< radius of normal estimation [m]
  /// CVFH: the angle between neighbouring normals within one smooth region [rad], and the
  /// distance between neighbours of one region [m].
  double cvfh_angle = 0.13;
  double cvfh_cluster_tolerance = 0.006;
  int nearest_views = 20;    ///< the views nearest in CVFH space that are tried
  int refined = 8;           ///< distinct hypotheses (view × roll) refined by ICP, best first
  int score_points = 100;    ///< segment points (evenly spread) that score hypotheses
  int icp_points = 400;      ///< segment points (evenly spread) that ICP aligns
  int icp_iterations = 20;   ///< per ICP stage (two stages: 10 mm then 4 mm correspondences)
  int model_points = 5000;   ///< samples of the model surface that ICP aligns to
  double max_error = 0.007;  ///< the gate on the error norm [m] (paper VI)
  /// Visibility (ours, beyond the paper): with the depth frame given, the model is rendered at
  /// each refined pose, and a pixel where the camera saw more than `see_through` behind the
  /// model's surface is a violation: the part cannot be there. The pose with the least
  /// error + visibility_weight × violation fraction wins, and is accepted only with at most
  /// `max_violations` of its pixels violated.
  double see_through = 0.005;       ///< [m]
  double visibility_weight = 0.02;  ///< [m]
  double max_violations = 0.15;
  /// A pose is ambiguous, and not accepted, when another refined pose (more than 5° or 5 mm
  /// away, modulo `symmetry`) costs less than this more [m].
  double ambiguity_margin = 0.0004;
  /// Frame ranking (ours, beyond the paper; off by default, `binpick collect --perception frame`
  /// turns it on, and the pipeline then segments by SegmentFrame): with the depth frame given,
  /// hypotheses and refined poses are judged by the whole frame instead of the segment alone. A
  /// pixel of the model is explained when the camera saw its surface within `explain_tolerance`;
  /// the best `frame_ranked` hypotheses (by the segment's points) are ranked again by explained
  /// pixels − through_weight × seen-through pixels (with twice the tolerances: they are coarse),
  /// the best `frame_refined` are refined by ICP on the segment, then aligned again `scene_rounds`
  /// times to every point of the frame they explain (a part seen in several segments, across a
  /// depth step, is fitted to all of them), and the best by the same rank wins. It is accepted with
  /// at most `frame_max_violations` of its pixels seen through, and is ambiguous when another pose,
  /// distinct modulo the symmetry, ranks within `ambiguity_fraction` of its explained pixels.
  /// Ranked with the hypotheses are the model's planar faces laid onto a segment that is one
  /// plane (or onto its planes, `frame_planes`) and, for a part of revolution (`symmetry`), its
  /// cylindrical bands laid onto a segment that is a piece of a cylinder of their radius, slid
  /// along it.
  bool frame_ranking = false;
  double explain_tolerance = 0.003;  ///< [m]
  int frame_nearest_views = 60;      ///< nearest_views, with frame ranking
  int frame_ranked = 150;
  /// (With the segment's planes laid on, on the bench's 205 brackets: 6 found 183, 8 found
  /// 185, 10 found 187 for a third more time; docs/performance.md.)
  int frame_refined = 8;
  /// With frame ranking, this many of the best refined poses (distinct) are polished: moved in
  /// steps down to 0.25 mm and 0.5° while that raises the frame's explained pixels (weighted by
  /// how close they are) less the seen-through ones. (With the segment's planes laid on, on the
  /// bench's forty bracket piles and thirty shaft piles, 6 found no part more than 4.)
  int frame_polished = 4;
  int scene_rounds = 2;
  double through_weight = 3;
  double frame_max_violations = 0.035;
  /// Of the segment's points within 3 mm of the model. EstimateSegments judges an estimate that
  /// fails this gate alone again once every candidate is committed, with the points on pixels
  /// that accepted estimates explain counted too (PoseEstimate::neighbour_fraction).
  double frame_min_inliers = 0.90;
  double ambiguity_fraction = 0.03;
  /// EstimateSegments with frame ranking: two touching segments are also estimated together
  /// when their box (along their principal axes, or turned as SegmentOf does) is at most this
  /// times the part's, extent by extent. (1.35 found 2 more brackets on one set of ten piles of
  /// the bench and none on two others, for 1.5 s a pile instead of 1.05 s: docs/performance.md.)
  double pair_fraction = 1.15;
  /// With frame ranking, this many of the best refined poses are also tried turned half a turn
  /// about each of the part's axes (x_O, y_O, z_O), once through the segment's centroid and once
  /// through the part's bounding-box centre: a face seen alone fits several faces of the part,
  /// either way round. Each costs six more refinements.
  int flipped = 3;
  /// With frame ranking, rounds of turning the winner (the best refined pose after polishing)
  /// half a turn about each of the part's axes (x_O, y_O, z_O) through the point midway through
  /// the part under the segment's centroid, each refined and judged by the frame: a face seen
  /// alone fits its plate turned over as well. A turn that explains the frame better is
  /// polished and becomes the winner of the next round. Each round costs three refinements;
  /// 0: none. (On the bench's thirty bracket piles, one round found 2 more brackets.)
  int frame_winner_turns = 1;
  /// With frame ranking, when a segment is not one plane, the model's planar faces are also laid
  /// onto up to this many of its planes (largest first: points within 1.5 mm of a plane, their
  /// normals within 12° of its normal, at least 30 of them and at most 90 % of the segment), as
  /// onto a segment that is one plane. A bracket seen from its side shows its base and its
  /// upright in one segment, and CVFH often misses it. 0: none. (On the bench's thirty bracket
  /// piles, 2 planes found 4 more brackets: docs/performance.md.)
  int frame_planes = 2;
  /// The inside of the container in W: the box's floor at lo.z, its inner walls at lo/hi x, y,
  /// their top at hi.z (above it a part may overhang the rim). With it, a refined pose that puts
  /// any of the model's vertices more than `container_margin` through the floor or a wall is
  /// impossible: it is not chosen while a possible pose exists, and never accepted. A part's
  /// half turn often fits the visible surface as well as the truth does, with its hidden leg
  /// through the floor.
  std::optional<Box> container_W;
  double container_margin = 0.002;  ///< [m]
  PartSymmetry symmetry;            ///< of the part: poses equal modulo it are not alternatives
  uint64_t seed = 1;                ///< of the model surface sampling
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// One segment's estimate.
struct PoseEstimate {
  Pose X_WO = Pose::Identity();
  /// The error norm: RMS distance of the segment's points to the model surface at X_WO [m].
  double error = 0;
  /// Fraction of the segment's points within 3 mm of the model surface at X_WO.
  double inlier_fraction = 0;
  /// Fraction of the model's pixels at X_WO where the camera saw through it (0 without a
  /// depth frame).
  double violations = 0;
  /// Fraction of the model's pixels at X_WO that the camera saw on its surface (0 without a
  /// depth frame).
  double explained = 0;
  int explained_pixels = 0;  ///< the pixels explained (0 without a frame)
  int through_pixels = 0;    ///< the model's pixels the camera saw through (0 without a frame)
  /// How far the model's vertices reach outside PoseEstimationConfig::container_W at X_WO [m]
  /// (0 inside, or without a container).
  double outside = 0;
  /// Another pose explains the points about as well (PoseEstimationConfig::ambiguity_margin).
  bool ambiguous = false;
  /// EstimateSegments: most of the pixels it explains belong to a part already estimated from
  /// a larger segment (the same part again, or a pose in conflict with it).
  bool claimed = false;
  /// EstimateSegments with frame ranking: the fraction of the segment's points that are not
  /// within 3 mm of the model at X_WO but on pixels that other accepted estimates explain (a
  /// neighbour's sliver in the segment). They count with inlier_fraction against
  /// PoseEstimationConfig::frame_min_inliers, once every other candidate is judged.
  double neighbour_fraction = 0;
  /// EstimateSegments with frame ranking: the estimate used this other segment's points as well
  /// (the two touch and together are part-sized: one part cut in two); -1 when not.
  int joined = -1;
  /// error <= max_error, violations <= max_violations, outside <= container_margin, not
  /// ambiguous and not claimed.
  bool accepted = false;
  /// EstimateSegments with a PriorPerception: the earlier frame's pose of this segment, judged
  /// again on this frame and its points by the same gates, not estimated again.
  bool kept = false;
  /// EstimateSegments with a PriorPerception: the segment changed a little (the part moved
  /// with the pick), and this is the earlier pose refined on it (ICP, the frame's alignment
  /// and polish: Estimate's last stages), not estimated from the database's views.
  bool tracked = false;
  int view = -1;       ///< the database view that gave the coarse pose (-1: a model face laid on)
  int hypotheses = 0;  ///< view × roll hypotheses scored
};

/// What EstimateSegments found on the frame before a pick from the same pile, for it to keep
/// (incremental perception, docs/perception.md#incremental-perception). A segment that is
/// mostly an earlier one keeps the earlier pose, judged again on the new frame by the same
/// gates, when the pick did not change its pixels; when it changed them, the earlier accepted
/// pose is tracked (refined on the new points) and judged. A pose that fails a gate, a new
/// segment, and a changed one whose earlier estimate was rejected are estimated from scratch.
struct PriorPerception {
  const DepthImage* frame = nullptr;  ///< the earlier frame, of the same camera
  std::span<const Segment> segments;  ///< its segments (indices into its cloud)
  /// EstimateSegments' result on it, one per segment.
  std::span<const std::optional<PoseEstimate>> estimates;
  /// A pixel changed when its depth moved by more than this, or its return appeared or
  /// vanished [m]: 6σ of the difference of two captures at 0.6 m (PileChangeThresholds).
  double depth_tolerance = 0.003;
  int grow = 2;  ///< the changed pixels are grown by this many pixels
  /// A segment with at most this fraction of its pixels changed keeps its earlier pose, judged
  /// again; one with more is tracked: its earlier pose refined on its new points.
  double max_changed = 0.02;
  /// The earlier segment (with the one it was joined with) and the new one share at least
  /// this fraction of each one's pixels, or the segment is estimated from scratch.
  double min_overlap = 0.6;
  /// Whether a changed segment's earlier accepted pose is tracked (otherwise it is estimated
  /// from scratch).
  bool track = true;
  /// Whether an unchanged segment whose earlier estimate was rejected (but not claimed) is
  /// estimated again; otherwise its earlier pose is judged again, and kept, accepted or not.
  bool reestimate_rejected = false;
  /// @throws std::invalid_argument naming the bad field, or when the frame is missing, of
  ///   another camera, or its segments and estimates do not fit it.
  void Validate() const;
};

/// The gates `estimate` failed when judged under `config`, in the order PoseEstimate::accepted
/// lists them: "error" (error > max_error), "violations" (violations above max_violations, or
/// frame_max_violations with frame ranking), "outside" (outside > container_margin),
/// "ambiguous", "claimed" and, with frame ranking, "inliers" (inlier_fraction below
/// frame_min_inliers, its neighbours' share not making up for it). Empty for an accepted
/// estimate. A rejected estimate that passes each of these by its stored values gives "other".
std::vector<std::string_view> FailedPoseGates(const PoseEstimate& estimate,
                                              const PoseEstimationConfig& config);

/// A part's view database and its estimator. Building it renders the views and a grid of the
/// nearest model samples (about 1.5 s for 162 views on 2 cores); Estimate is const and safe to
/// call from several threads.
class PoseEstimator {
 public:
  /// @throws std::invalid_argument for an invalid config or an empty mesh.
  PoseEstimator(const TriangleMesh& mesh_O, const PoseEstimationConfig& config);
  /// The estimator of `built`'s part with `config`'s settings of estimation (another
  /// perception, another container): its view database and model copied from built's, in
  /// milliseconds, instead of built again; it gives what PoseEstimator(mesh, config) gives.
  /// @throws std::invalid_argument for an invalid config, or one that differs from built's in
  ///   a setting the database is made of (sphere_subdivisions, view_distance, voxel,
  ///   normal_radius, cvfh_angle, cvfh_cluster_tolerance, model_points, seed, symmetry), named.
  PoseEstimator(const PoseEstimator& built, const PoseEstimationConfig& config);
  /// The estimator of mesh_O with `config` whose view database and model are read from
  /// `saved` (SaveViews of an estimator of the same mesh and database settings), in tens of
  /// milliseconds instead of built: it gives what PoseEstimator(mesh_O, config) gives.
  /// @throws std::invalid_argument for an invalid config, or when `saved` is not a view
  ///   database of this format, its checksum fails, it ends early, it was made of another
  ///   mesh, or it differs from config in a setting the database is made of (named).
  PoseEstimator(const TriangleMesh& mesh_O, const PoseEstimationConfig& config,
                std::span<const uint8_t> saved);
  ~PoseEstimator();
  PoseEstimator(const PoseEstimator&) = delete;
  PoseEstimator& operator=(const PoseEstimator&) = delete;

  const PoseEstimationConfig& config() const;
  int num_views() const;
  /// The view database and model as bytes, for PoseEstimator(mesh, config, saved): a magic,
  /// a format number, a checksum, the mesh's digest, the settings they are made of, then the
  /// model's samples and grid and each view's pose, points, normals and descriptors
  /// (little-endian, about 10 MB for the built-in parts).
  std::vector<uint8_t> SaveViews() const;
  /// What the view database of mesh_O with `config` is made of, as bytes: the mesh's vertices
  /// and faces and the database settings (those PoseEstimator(built, config) names). Equal
  /// keys give equal databases; a cache names its files by them.
  static std::vector<uint8_t> DatabaseKey(const TriangleMesh& mesh_O,
                                          const PoseEstimationConfig& config);

  /// The pose of the part seen as `points_W` by a camera at X_WC. With `frame` (the depth
  /// frame the points come from) poses are also checked for visibility. nullopt when the
  /// segment gives no descriptor (too few points after downsampling).
  std::optional<PoseEstimate> Estimate(std::span<const Eigen::Vector3f> points_W, const Pose& X_WC,
                                       const DepthImage* frame = nullptr) const;

  /// The error norm, inliers and visibility violations of the part at X_WO against the
  /// points (all of them, not downsampled): what Estimate judges its poses by.
  PoseEstimate Evaluate(std::span<const Eigen::Vector3f> points_W, const Pose& X_WO,
                        const DepthImage* frame = nullptr) const;

  /// Estimate for the part-sized segments of `cloud_W` (DepthImageToCloud of `frame`), largest
  /// first, in parallel (TBB) and committed in order. The pixels an accepted estimate explains are
  /// claimed: a later segment mostly claimed is not estimated (a piece of a part already
  /// found), and a later estimate mostly on claimed pixels is not accepted (`claimed`).
  /// Entries of other segments, and of segments without a descriptor, are nullopt.
  /// Deterministic: the result does not depend on the number of threads.
  /// With `prior` (the same pile before a pick), a candidate that is mostly an earlier one keeps
  /// its earlier pose when the pick did not change its pixels (PoseEstimate::kept), or tracks
  /// it when it did (PoseEstimate::tracked), if that passes the gates again on this frame.
  /// @throws std::invalid_argument if the cloud does not match the frame, a segment's index
  ///   lies outside it, or `prior` is invalid (PriorPerception::Validate).
  std::vector<std::optional<PoseEstimate>> EstimateSegments(
      const DepthImage& frame, const std::vector<Eigen::Vector3f>& cloud_W,
      std::span<const Segment> segments, const PriorPerception* prior = nullptr) const;

 private:
  // Estimate, and the frame pixels the estimate explains (with a frame).
  std::optional<PoseEstimate> Estimate(std::span<const Eigen::Vector3f> points_W, const Pose& X_WC,
                                       const DepthImage* frame, std::vector<int>* pixels) const;
  // Evaluate, and the frame pixels the pose explains.
  PoseEstimate Evaluate(std::span<const Eigen::Vector3f> points_W, const Pose& X_WO,
                        const DepthImage* frame, std::vector<int>* pixels) const;
  // The part near X_WO refined on the points (seen by a camera at frame.X_WC): ICP from X_WO,
  // then with frame ranking aligned to the frame's points it explains and polished; judged by
  // the gates (not ambiguous); the frame pixels it explains into `pixels`.
  PoseEstimate Track(std::span<const Eigen::Vector3f> points_W, const Pose& X_WO,
                     const DepthImage& frame, std::vector<int>* pixels) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The vertices of an icosahedron subdivided `subdivisions` times, on the unit sphere.
std::vector<Eigen::Vector3d> TessellatedSphere(int subdivisions);

}  // namespace binpick::core
