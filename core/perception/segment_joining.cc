// PoseEstimator::EstimateSegments: every part-sized segment estimated, and with frame ranking
// also the pairs of touching segments that together are part-sized, largest first, estimated in
// parallel and committed in order against the pixels accepted estimates claim.
#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <utility>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/depth_sensor.h"
#include "core/error.h"
#include "core/perception/pose_internal.h"

namespace binpick::core {

using Eigen::Vector3f;

namespace {

// A later candidate mostly (this fraction of its pixels) claimed is not estimated; a later
// estimate mostly on claimed pixels is not accepted.
constexpr double kClaimed = 0.5;
// Two segments touch where their pixels come within kReach px, at kMinContacts pairs of pixels.
constexpr int kReach = 3;
constexpr int kMinContacts = 5;

// A segment, or a pair of touching segments, to estimate.
struct Candidate {
  std::vector<int> segments;  // the first is the larger
  size_t points = 0;
};

// The points of the segments `segs`, in order.
std::vector<Vector3f> SegmentPoints(const std::vector<Vector3f>& cloud_W,
                                    std::span<const Segment> segments,
                                    const std::vector<int>& segs) {
  std::vector<Vector3f> points;
  for (const int s : segs) {
    for (const int i : segments[static_cast<size_t>(s)].indices)
      points.push_back(cloud_W[static_cast<size_t>(i)]);
  }
  return points;
}

// Pairs of segments and the pairs of their pixels within kReach px of each other.
std::map<std::pair<int, int>, int> Touching(const DepthImage& frame,
                                            std::span<const Segment> segments,
                                            const std::vector<int>& pixel_of) {
  const int w = frame.camera.width, h = frame.camera.height;
  std::vector<int> label(frame.depth.size(), -1);
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices)
      label[static_cast<size_t>(pixel_of[static_cast<size_t>(i)])] = static_cast<int>(s);
  }
  std::map<std::pair<int, int>, int> touching;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int a = label[static_cast<size_t>(v * w + u)];
      if (a < 0) continue;
      for (int dv = 0; dv <= kReach; ++dv) {
        for (int du = -kReach; du <= kReach; ++du) {
          if ((dv == 0 && du <= 0) || u + du < 0 || u + du >= w || v + dv >= h) continue;
          const int b = label[static_cast<size_t>((v + dv) * w + u + du)];
          if (b >= 0 && b != a) ++touching[std::minmax(a, b)];
        }
      }
    }
  }
  return touching;
}

// Each part-sized segment, and each pair of segments that touch in the image and together are
// about the part's size (SegmentFrame cuts a part at a depth step or a concave edge: its base
// and the top of its upright, say); largest first.
std::vector<Candidate> FrameCandidates(const internal::PoseModel& m, const DepthImage& frame,
                                       const std::vector<Vector3f>& cloud_W,
                                       std::span<const Segment> segments,
                                       const std::vector<int>& pixel_of) {
  Eigen::Vector3d part = m.bounds.Size();
  std::sort(part.data(), part.data() + 3, std::greater<>());
  // a pair is a candidate when its box, along its principal axes or turned, is at most
  // pair_fraction × the part's (a bracket seen from several sides is a 3-D L; its box along its
  // principal axes can be larger than the part's)
  SegmentationConfig pair_sized;
  pair_sized.part_extents = part;
  pair_sized.min_fraction = 0;
  pair_sized.max_fraction = m.config.pair_fraction;
  std::vector<Candidate> candidates;
  for (size_t s = 0; s < segments.size(); ++s) {
    if (segments[s].part_sized)
      candidates.push_back({{static_cast<int>(s)}, segments[s].indices.size()});
  }
  for (const auto& [pair, contacts] : Touching(frame, segments, pixel_of)) {
    if (contacts < kMinContacts) continue;
    auto [a, b] = pair;
    if (segments[static_cast<size_t>(b)].indices.size() >
        segments[static_cast<size_t>(a)].indices.size()) {
      std::swap(a, b);
    }
    std::vector<int> indices = segments[static_cast<size_t>(a)].indices;
    indices.insert(indices.end(), segments[static_cast<size_t>(b)].indices.begin(),
                   segments[static_cast<size_t>(b)].indices.end());
    if (!SegmentOf(cloud_W, indices, pair_sized).part_sized) continue;
    candidates.push_back({{a, b}, indices.size()});
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) { return x.points > y.points; });
  return candidates;
}

// The claims of committed estimates, and what is recorded per segment. A pair's estimate is
// recorded under its larger segment (`joined` names the other).
class Claims {
 public:
  Claims(const internal::PoseModel& m, const std::vector<Vector3f>& cloud_W,
         std::span<const Segment> segments, const std::vector<int>& pixel_of, size_t pixels,
         std::vector<std::optional<PoseEstimate>>& out)
      : m_(m),
        cloud_W_(cloud_W),
        segments_(segments),
        pixel_of_(pixel_of),
        claimed_(pixels, 0),
        done_(segments.size(), 0),
        out_(out) {}

  std::vector<Vector3f> PointsOf(const std::vector<int>& segs) const {
    return SegmentPoints(cloud_W_, segments_, segs);
  }
  // Whether the candidate is ruled out: its segment has an accepted estimate, or its pixels
  // are mostly claimed. (Claims only grow: once ruled out, always.)
  bool Skipped(const Candidate& c) const {
    return done_[static_cast<size_t>(c.segments[0])] || ClaimedFraction(PixelsOf(c)) >= kClaimed;
  }
  // Candidate i's estimate, judged against the claims committed so far.
  void Commit(size_t i, const Candidate& c, std::optional<PoseEstimate>& e,
              std::vector<int>& explained) {
    if (!e || Skipped(c)) return;
    const size_t s = static_cast<size_t>(c.segments[0]);
    if (e->accepted && ClaimedFraction(explained) >= kClaimed) {
      e->accepted = false;
      e->claimed = true;
    }
    if (e->accepted) {
      Accept(c, e, explained);
    } else if (!out_[s] || c.segments.size() == 1) {
      // a segment's own estimate, rejected, is kept over a rejected pair's
      if (PassesAllButInliers(*e)) deferred_.push_back({i, *e, std::move(explained)});
      out_[s] = std::move(e);
    }
  }
  // The estimates rejected by the inlier gate alone, judged again in order, until none more is
  // accepted, with the points on pixels that accepted neighbours explain counted as explained
  // (a neighbour's sliver in the segment).
  void JudgeDeferred(const std::vector<Candidate>& candidates);

 private:
  struct Deferred {
    size_t candidate;
    PoseEstimate estimate;
    std::vector<int> explained;
  };
  std::vector<int> PixelsOf(const Candidate& c) const {
    std::vector<int> pixels;
    for (const int s : c.segments) {
      for (const int i : segments_[static_cast<size_t>(s)].indices)
        pixels.push_back(pixel_of_[static_cast<size_t>(i)]);
    }
    return pixels;
  }
  double ClaimedFraction(const std::vector<int>& pixels) const {
    if (pixels.empty()) return 0.0;
    size_t n = 0;
    for (const int p : pixels) n += claimed_[static_cast<size_t>(p)];
    return n / static_cast<double>(pixels.size());
  }
  bool PassesAllButInliers(const PoseEstimate& e) const {
    return !e.claimed && m_.PassesAllButInliers(e, true) &&
           e.inlier_fraction < m_.config.frame_min_inliers;
  }
  void Accept(const Candidate& c, std::optional<PoseEstimate>& e,
              const std::vector<int>& explained) {
    for (const int p : explained) claimed_[static_cast<size_t>(p)] = 1;
    out_[static_cast<size_t>(c.segments[0])] = std::move(e);
    for (const int other : c.segments) done_[static_cast<size_t>(other)] = 1;
  }

  const internal::PoseModel& m_;
  const std::vector<Vector3f>& cloud_W_;
  std::span<const Segment> segments_;
  const std::vector<int>& pixel_of_;
  std::vector<uint8_t> claimed_;  // per pixel of the frame
  std::vector<uint8_t> done_;     // per segment: has an accepted estimate recorded
  std::vector<std::optional<PoseEstimate>>& out_;
  std::vector<Deferred> deferred_;
};

void Claims::JudgeDeferred(const std::vector<Candidate>& candidates) {
  for (bool more = true; more;) {
    more = false;
    for (Deferred& d : deferred_) {
      const Candidate& c = candidates[d.candidate];
      // (a pair of which one segment now has an estimate of its own is not one part)
      if (d.estimate.accepted || Skipped(c) || ClaimedFraction(d.explained) >= kClaimed ||
          std::any_of(c.segments.begin(), c.segments.end(),
                      [&](int seg) { return done_[static_cast<size_t>(seg)] != 0; })) {
        continue;
      }
      const std::vector<Vector3f> points = PointsOf(c.segments);
      const std::vector<int> pixels = PixelsOf(c);
      const Eigen::Isometry3f X_OW = d.estimate.X_WO.inverse().cast<float>();
      size_t neighbours = 0, own = 0;
      for (size_t k = 0; k < points.size(); ++k) {
        if (m_.NearestSq(X_OW * points[k]) <= internal::kInlierRadius * internal::kInlierRadius) {
          ++own;
        } else {
          neighbours += claimed_[static_cast<size_t>(pixels[k])];
        }
      }
      const double n = static_cast<double>(std::max<size_t>(1, points.size()));
      if ((own + neighbours) / n < m_.config.frame_min_inliers) continue;
      d.estimate.accepted = true;
      d.estimate.neighbour_fraction = neighbours / n;
      std::optional<PoseEstimate> e = d.estimate;
      Accept(c, e, d.explained);
      more = true;
    }
  }
}

}  // namespace

std::vector<std::optional<PoseEstimate>> PoseEstimator::EstimateSegments(
    const DepthImage& frame, const std::vector<Vector3f>& cloud_W,
    std::span<const Segment> segments, const PriorPerception* prior) const {
  const Impl& m = *impl_;
  std::vector<std::optional<PoseEstimate>> out(segments.size());
  const std::vector<int> pixel_of = CloudPixels(frame);  // cloud index -> pixel
  BINPICK_THROW_UNLESS(pixel_of.size() == cloud_W.size(),
                       "EstimateSegments: the cloud has " << cloud_W.size() << " points, the frame "
                                                          << pixel_of.size() << " returns");
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices) {
      BINPICK_THROW_UNLESS(i >= 0 && static_cast<size_t>(i) < cloud_W.size(),
                           "EstimateSegments: segment " << s << " has point index " << i
                                                        << " outside the cloud of "
                                                        << cloud_W.size());
    }
  }
  std::optional<internal::PriorMatch> match;
  if (prior != nullptr) {
    prior->Validate();
    BINPICK_THROW_UNLESS(SameCamera(*prior->frame, frame),
                         "EstimateSegments: the prior frame is not of this frame's camera");
    match.emplace(*prior, frame);
  }
  // With a prior: the earlier estimate of a candidate the pick did not change, judged again on
  // this frame by the same gates (and the pixels it explains), or of one it changed a little,
  // refined from its earlier pose; nullopt when it is to be estimated from scratch: new, much
  // changed, claimed before, or a pose accepted before that fails a gate now.
  const auto pixels_of = [&](const std::vector<int>& segs) {
    std::vector<int> pixels;
    for (const int seg : segs) {
      for (const int i : segments[static_cast<size_t>(seg)].indices)
        pixels.push_back(pixel_of[static_cast<size_t>(i)]);
    }
    return pixels;
  };
  // With a prior: a pair of segments that are two earlier segments the earlier perception did
  // not join (it judged them two parts, or not one) is not estimated again.
  const auto separate_before = [&](const std::vector<int>& segs) {
    return match && segs.size() == 2 &&
           match->SeparateBefore(pixels_of({segs[0]}), pixels_of({segs[1]}));
  };
  const auto keep = [&](const std::vector<int>& segs, const std::vector<Vector3f>& points,
                        std::vector<int>* explained) -> std::optional<PoseEstimate> {
    if (!match) return std::nullopt;
    const std::vector<int> pixels = pixels_of(segs);
    const std::optional<internal::PriorMatch::Match> found = match->Find(pixels);
    if (!found) return std::nullopt;
    const PoseEstimate& before = *prior->estimates[found->estimate];
    if (before.claimed) return std::nullopt;
    const bool unchanged = found->changed <= prior->max_changed;
    if (!unchanged && !(before.accepted && prior->track)) return std::nullopt;
    if (unchanged && !before.accepted && prior->reestimate_rejected) return std::nullopt;
    const bool by_frame = m.config.frame_ranking;
    PoseEstimate e = unchanged ? Evaluate(points, before.X_WO, &frame, explained)
                               : Track(points, before.X_WO, frame, explained);
    if (unchanged) {
      e.ambiguous = before.ambiguous;
      e.accepted = m.Accepts(e, by_frame);
    }
    e.view = before.view;
    e.hypotheses = before.hypotheses;
    e.joined = segs.size() > 1 ? segs[1] : -1;
    e.kept = unchanged;
    e.tracked = !unchanged;
    if (before.accepted && !e.accepted) return std::nullopt;
    return e;
  };
  if (!m.config.frame_ranking) {
    // every part-sized segment on its own, all in parallel
    tbb::parallel_for(size_t{0}, segments.size(), [&](size_t s) {
      if (!segments[s].part_sized) return;
      const std::vector<int> segs{static_cast<int>(s)};
      const std::vector<Vector3f> points = SegmentPoints(cloud_W, segments, segs);
      out[s] = keep(segs, points, nullptr);
      if (!out[s]) out[s] = Estimate(points, frame.X_WC, &frame);
    });
    return out;
  }
  Claims claims(m, cloud_W, segments, pixel_of, frame.depth.size(), out);

  const std::vector<Candidate> candidates = FrameCandidates(m, frame, cloud_W, segments, pixel_of);
  // Estimated in parallel, committed in order: candidate i is judged against the claims of
  // candidates 0..i-1 only, whatever the number of threads. Each thread takes the next
  // candidate and estimates it at once, unless the claims committed so far already rule it out
  // (claims only grow, so they still will at its turn). Whoever finishes the first candidate not
  // yet committed commits it and every finished one after it. A candidate estimated early and
  // then ruled out at its turn (a piece of a pair accepted meanwhile) is dropped; its time is the
  // price of never waiting for a slower estimate.
  struct Result {
    bool finished = false, estimated = false;
    std::optional<PoseEstimate> estimate;
    std::vector<int> explained;
  };
  std::vector<Result> results(candidates.size());
  std::mutex mutex;  // guards results' flags, claims, out and committed
  size_t committed = 0;
  std::atomic<size_t> next{0};
  const int threads = std::max(1, tbb::this_task_arena::max_concurrency());
  tbb::parallel_for(0, threads, [&](int) {
    for (size_t i = next++; i < candidates.size(); i = next++) {
      const Candidate& c = candidates[i];
      Result& r = results[i];
      {
        const std::lock_guard<std::mutex> lock(mutex);
        r.estimated = !claims.Skipped(c);
      }
      if (r.estimated && separate_before(c.segments)) r.estimated = false;
      if (r.estimated) {
        const std::vector<Vector3f> points = claims.PointsOf(c.segments);
        r.estimate = keep(c.segments, points, &r.explained);
        if (!r.estimate) {
          r.explained.clear();
          r.estimate = Estimate(points, frame.X_WC, &frame, &r.explained);
        }
        if (r.estimate && c.segments.size() > 1) r.estimate->joined = c.segments[1];
      }
      const std::lock_guard<std::mutex> lock(mutex);
      r.finished = true;
      for (; committed < candidates.size() && results[committed].finished; ++committed) {
        Result& done = results[committed];
        if (done.estimated) {
          claims.Commit(committed, candidates[committed], done.estimate, done.explained);
        }
        done = Result{true, false, std::nullopt, {}};  // free it
      }
    }
  });
  BINPICK_DEMAND(committed == candidates.size());
  claims.JudgeDeferred(candidates);
  return out;
}

}  // namespace binpick::core
