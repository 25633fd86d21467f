// Incremental perception: which pixels a pick changed, and which earlier estimates
// EstimateSegments may keep (docs/perception.md#incremental-perception).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

#include "core/error.h"
#include "core/perception/pose_internal.h"

namespace binpick::core {

void PriorPerception::Validate() const {
  BINPICK_THROW_UNLESS(frame != nullptr, "prior perception has no frame");
  frame->Validate();
  BINPICK_THROW_UNLESS(std::isfinite(depth_tolerance) && depth_tolerance >= 0,
                       "prior perception depth_tolerance must be >= 0 m, got " << depth_tolerance);
  BINPICK_THROW_UNLESS(grow >= 0 && grow <= 16,
                       "prior perception grow must be in [0, 16] px, got " << grow);
  BINPICK_THROW_UNLESS(max_changed >= 0 && max_changed <= 1,
                       "prior perception max_changed must be in [0, 1], got " << max_changed);
  BINPICK_THROW_UNLESS(min_overlap > 0 && min_overlap <= 1,
                       "prior perception min_overlap must be in (0, 1], got " << min_overlap);
  BINPICK_THROW_UNLESS(estimates.size() == segments.size(),
                       "prior perception has " << estimates.size() << " estimates for "
                                               << segments.size() << " segments");
  const size_t points = static_cast<size_t>(
      std::count_if(frame->depth.begin(), frame->depth.end(), [](uint16_t d) { return d > 0; }));
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices) {
      BINPICK_THROW_UNLESS(i >= 0 && static_cast<size_t>(i) < points,
                           "prior perception segment " << s << " has point index " << i
                                                       << " outside its frame's cloud of "
                                                       << points);
    }
    if (const auto& e = estimates[s]; e && e->joined >= 0) {
      BINPICK_THROW_UNLESS(static_cast<size_t>(e->joined) < segments.size(),
                           "prior perception estimate " << s << " is joined with segment "
                                                        << e->joined << " of " << segments.size());
    }
  }
}

namespace internal {

PriorMatch::PriorMatch(const PriorPerception& prior, const DepthImage& frame) : prior_(prior) {
  const DepthImage& before = *prior.frame;
  const int w = frame.camera.width, h = frame.camera.height;
  const size_t n = frame.depth.size();
  const double tolerance = prior.depth_tolerance / frame.depth_unit;  // [counts]
  std::vector<uint8_t> changed(n, 0);
  for (size_t p = 0; p < n; ++p) {
    const int a = before.depth[p], b = frame.depth[p];
    changed[p] = (a == 0) != (b == 0) || std::abs(a - b) > tolerance;
  }
  // grown by `grow` pixels (a square), rows then columns
  changed_ = changed;
  const int g = prior.grow;
  if (g > 0) {
    std::vector<uint8_t> rows(n, 0);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        if (!changed[static_cast<size_t>(v * w + u)]) continue;
        for (int du = std::max(0, u - g); du <= std::min(w - 1, u + g); ++du)
          rows[static_cast<size_t>(v * w + du)] = 1;
      }
    }
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        if (!rows[static_cast<size_t>(v * w + u)]) continue;
        for (int dv = std::max(0, v - g); dv <= std::min(h - 1, v + g); ++dv)
          changed_[static_cast<size_t>(dv * w + u)] = 1;
      }
    }
  }
  // the earlier segments' pixels, and the estimate each segment is part of (its own, or the
  // pair's it was joined into)
  const std::vector<int> pixel_of = CloudPixels(before);
  label_.assign(n, -1);
  segment_pixels_.assign(prior.segments.size(), 0);
  for (size_t s = 0; s < prior.segments.size(); ++s) {
    for (const int i : prior.segments[s].indices)
      label_[static_cast<size_t>(pixel_of[static_cast<size_t>(i)])] = static_cast<int>(s);
    segment_pixels_[s] = prior.segments[s].indices.size();
  }
  owner_.assign(prior.segments.size(), -1);
  owner_pixels_.assign(prior.estimates.size(), 0);
  for (size_t s = 0; s < prior.estimates.size(); ++s) {
    const auto& e = prior.estimates[s];
    if (!e) continue;
    owner_[s] = static_cast<int>(s);
    owner_pixels_[s] = segment_pixels_[s];
    if (e->joined >= 0) owner_pixels_[s] += segment_pixels_[static_cast<size_t>(e->joined)];
  }
  for (size_t s = 0; s < prior.estimates.size(); ++s) {
    const auto& e = prior.estimates[s];
    if (e && e->joined >= 0 && owner_[static_cast<size_t>(e->joined)] < 0)
      owner_[static_cast<size_t>(e->joined)] = static_cast<int>(s);
  }
}

std::optional<PriorMatch::Match> PriorMatch::Find(const std::vector<int>& pixels) const {
  if (pixels.empty()) return std::nullopt;
  size_t changed = 0;
  std::map<int, size_t> by_owner;  // earlier estimate -> the candidate's pixels in it
  for (const int p : pixels) {
    changed += changed_[static_cast<size_t>(p)];
    const int s = label_[static_cast<size_t>(p)];
    if (s >= 0 && owner_[static_cast<size_t>(s)] >= 0) ++by_owner[owner_[static_cast<size_t>(s)]];
  }
  const auto best =
      std::max_element(by_owner.begin(), by_owner.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  if (best == by_owner.end()) return std::nullopt;
  const size_t k = static_cast<size_t>(best->first);
  const double shared = static_cast<double>(best->second);
  if (shared < prior_.min_overlap * static_cast<double>(pixels.size()) ||
      shared < prior_.min_overlap * static_cast<double>(owner_pixels_[k])) {
    return std::nullopt;
  }
  return Match{k, static_cast<double>(changed) / static_cast<double>(pixels.size())};
}

std::optional<int> PriorMatch::EarlierSegment(const std::vector<int>& pixels) const {
  std::map<int, size_t> by_segment;
  for (const int p : pixels) {
    if (const int s = label_[static_cast<size_t>(p)]; s >= 0) ++by_segment[s];
  }
  const auto best =
      std::max_element(by_segment.begin(), by_segment.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  if (best == by_segment.end()) return std::nullopt;
  const double shared = static_cast<double>(best->second);
  if (shared < prior_.min_overlap * static_cast<double>(pixels.size()) ||
      shared < prior_.min_overlap *
                   static_cast<double>(segment_pixels_[static_cast<size_t>(best->first)])) {
    return std::nullopt;
  }
  return best->first;
}

bool PriorMatch::SeparateBefore(const std::vector<int>& first,
                                const std::vector<int>& second) const {
  const std::optional<int> a = EarlierSegment(first), b = EarlierSegment(second);
  if (!a || !b || *a == *b) return false;
  // (a pair's estimate is recorded under its larger segment; joined names the other)
  const auto& ea = prior_.estimates[static_cast<size_t>(*a)];
  const auto& eb = prior_.estimates[static_cast<size_t>(*b)];
  if ((ea && ea->joined == *b) || (eb && eb->joined == *a)) return false;
  return true;
}

}  // namespace internal
}  // namespace binpick::core
