#include "core/random_forest.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/byte_io.h"
#include "core/error.h"
#include "core/random.h"

namespace binpick::core {

void ForestParams::Validate() const {
  BINPICK_THROW_UNLESS(num_trees >= 1 && num_trees <= 100000,
                       "forest num_trees must be in [1, 100000], got " << num_trees);
  BINPICK_THROW_UNLESS(max_depth >= 0 && max_depth <= 64,
                       "forest max_depth must be in [0, 64], got " << max_depth);
  BINPICK_THROW_UNLESS(std::isfinite(subsample) && subsample > 0 && subsample <= 1,
                       "forest subsample must be in (0, 1], got " << subsample);
  BINPICK_THROW_UNLESS(min_samples_split >= 2,
                       "forest min_samples_split must be >= 2, got " << min_samples_split);
  BINPICK_THROW_UNLESS(features_per_split >= 0,
                       "forest features_per_split must be >= 0, got " << features_per_split);
}

RandomForest::RandomForest(FeatureLayout layout, ForestParams params, int input_dim,
                           std::vector<std::vector<TreeNode>> trees)
    : Discriminator(DefaultThreshold(ModelKind::kRandomForest)),
      layout_(layout),
      params_(params),
      input_dim_(input_dim),
      trees_(std::move(trees)) {
  BINPICK_THROW_UNLESS(input_dim_ > 0, "forest input dimension must be > 0, got " << input_dim_);
  BINPICK_THROW_UNLESS(!trees_.empty(), "forest has no trees");
  // every child index must point forward inside its tree, so prediction always ends at a leaf
  for (std::size_t t = 0; t < trees_.size(); ++t) {
    const auto& nodes = trees_[t];
    BINPICK_THROW_UNLESS(!nodes.empty(), "forest tree " << t << " has no nodes");
    const int n = static_cast<int>(nodes.size());
    for (int i = 0; i < n; ++i) {
      const TreeNode& node = nodes[i];
      BINPICK_THROW_UNLESS(std::isfinite(node.value) && node.value >= 0 && node.value <= 1,
                           "forest tree " << t << " node " << i << " has value " << node.value);
      if (node.feature < 0) continue;
      BINPICK_THROW_UNLESS(node.feature < input_dim_ && std::isfinite(node.threshold) &&
                               node.left > i && node.left < n && node.right > i && node.right < n,
                           "forest tree " << t << " node " << i << " is malformed");
    }
  }
  // the inference layout, breadth-first per tree
  for (const auto& nodes : trees_) {
    const int32_t root = static_cast<int32_t>(flat_.size());
    roots_.push_back(root);
    std::vector<std::pair<int, int>> queue = {{0, 0}};  // (node, depth)
    flat_.push_back({});
    leaf_value_.push_back(0);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const auto [i, depth] = queue[q];
      const TreeNode& node = nodes[i];
      const int32_t at = root + static_cast<int32_t>(q);
      if (node.feature < 0) {
        flat_[at] = {INFINITY, 0, at};
        leaf_value_[at] = node.value;
        depth_ = std::max(depth_, depth);
        continue;
      }
      flat_[at] = {node.threshold, node.feature, root + static_cast<int32_t>(queue.size())};
      queue.emplace_back(node.left, depth + 1);
      queue.emplace_back(node.right, depth + 1);
      flat_.resize(flat_.size() + 2);
      leaf_value_.resize(flat_.size(), 0);
    }
  }
}

Prediction RandomForest::PredictVector(const Eigen::VectorXd& x) const {
  BINPICK_THROW_UNLESS(x.size() == input_dim_,
                       "forest expects " << input_dim_ << " features, got " << x.size());
  BINPICK_THROW_UNLESS(x.allFinite(), "forest input has a non-finite value");
  const double* v = x.data();
  const FlatNode* flat = flat_.data();
  const std::size_t trees = roots_.size();
  // walk eight trees side by side, `depth_` steps each: go right (left + 1) iff x > threshold
  constexpr std::size_t kLanes = 8;
  double sum = 0;
  for (std::size_t t0 = 0; t0 < trees; t0 += kLanes) {
    const std::size_t lanes = std::min(kLanes, trees - t0);
    int32_t at[kLanes];
    for (std::size_t k = 0; k < lanes; ++k) at[k] = roots_[t0 + k];
    for (int step = 0; step < depth_; ++step) {
      for (std::size_t k = 0; k < lanes; ++k) {
        const FlatNode& n = flat[at[k]];
        at[k] = n.left + (v[n.feature] > n.threshold ? 1 : 0);
      }
    }
    for (std::size_t k = 0; k < lanes; ++k) sum += leaf_value_[at[k]];
  }
  const double p = sum / static_cast<double>(trees);
  return Verdict(p);
}

std::vector<uint8_t> RandomForest::Serialize() const {
  internal::ByteWriter w;
  internal::PutLayout(w, layout_);
  w.Put<uint32_t>(static_cast<uint32_t>(input_dim_));
  w.Put<int32_t>(params_.num_trees);
  w.Put<int32_t>(params_.max_depth);
  w.Put(params_.subsample);
  w.Put<int32_t>(params_.min_samples_split);
  w.Put<int32_t>(params_.features_per_split);
  w.Put<uint64_t>(params_.seed);
  w.Put<uint32_t>(static_cast<uint32_t>(trees_.size()));
  for (const auto& nodes : trees_) {
    w.Put<uint32_t>(static_cast<uint32_t>(nodes.size()));
    for (const TreeNode& n : nodes) {
      w.Put(n.feature);
      w.Put(n.threshold);
      w.Put(n.left);
      w.Put(n.right);
      w.Put(n.value);
      w.Put(n.count);
    }
  }
  return internal::WrapModel(*this, w.bytes());
}

std::unique_ptr<RandomForest> RandomForest::FromPayload(std::span<const uint8_t> payload) {
  internal::ByteReader r(payload);
  const FeatureLayout layout = internal::GetLayout(r);
  const uint32_t dim = r.Get<uint32_t>("forest dimension");
  ForestParams p;
  p.num_trees = r.Get<int32_t>("forest params");
  p.max_depth = r.Get<int32_t>("forest params");
  p.subsample = r.Get<double>("forest params");
  p.min_samples_split = r.Get<int32_t>("forest params");
  p.features_per_split = r.Get<int32_t>("forest params");
  p.seed = r.Get<uint64_t>("forest params");
  const uint32_t num_trees = r.Get<uint32_t>("tree count");
  // each node takes 36 bytes: refuse counts the payload cannot hold before allocating
  constexpr std::size_t kNodeBytes = 4 + 8 + 4 + 4 + 8 + 4;
  if (num_trees == 0 || num_trees > r.remaining() / (4 + kNodeBytes)) {
    throw ModelFormatError("forest tree count " + std::to_string(num_trees) +
                           " does not fit the payload");
  }
  std::vector<std::vector<TreeNode>> trees(num_trees);
  for (auto& nodes : trees) {
    const uint32_t n = r.Get<uint32_t>("node count");
    if (n == 0 || n > r.remaining() / kNodeBytes) {
      throw ModelFormatError("forest node count " + std::to_string(n) +
                             " does not fit the payload");
    }
    nodes.resize(n);
    for (TreeNode& node : nodes) {
      node.feature = r.Get<int32_t>("node");
      node.threshold = r.Get<double>("node");
      node.left = r.Get<int32_t>("node");
      node.right = r.Get<int32_t>("node");
      node.value = r.Get<double>("node");
      node.count = r.Get<uint32_t>("node");
    }
  }
  if (r.remaining() != 0) throw ModelFormatError("forest payload has trailing bytes");
  try {
    p.Validate();
    return std::make_unique<RandomForest>(layout, p, static_cast<int>(dim), std::move(trees));
  } catch (const std::invalid_argument& e) {
    throw ModelFormatError(std::string("forest payload is inconsistent: ") + e.what());
  }
}

namespace {

// Grows one CART tree on presorted per-feature sample lists. Each list entry carries the
// feature value and label beside the sample index, so split search and partitioning read
// memory in order.
class TreeBuilder {
 public:
  TreeBuilder(const Dataset& data, const ForestParams& params,
              const std::vector<std::vector<int>>& presorted)
      : data_(data),
        params_(params),
        presorted_(presorted),
        dim_(static_cast<int>(data.x.cols())) {}

  // one tree on `subset`; the builder's buffers are reused from tree to tree
  std::vector<TreeNode> Build(const std::vector<int>& subset, Rng& rng) {
    rng_ = &rng;
    // per-feature lists of the subset's samples in ascending feature order
    std::vector<char> in_subset(data_.size(), 0);
    for (int i : subset) in_subset[i] = 1;
    lists_.resize(dim_);
    for (int f = 0; f < dim_; ++f) {
      // branch-free filter: write every entry, advance only past the subset's
      auto& list = lists_[f];
      list.resize(presorted_[f].size() + 1);
      std::size_t k = 0;
      for (int i : presorted_[f]) {
        list[k] = {data_.x(i, f), i, static_cast<int8_t>(data_.y[i] > 0)};
        k += static_cast<std::size_t>(in_subset[i]);
      }
      list.resize(k);
    }
    goes_left_.assign(data_.size(), 0);
    scratch_.resize(subset.size() + 1);
    nodes_.clear();
    int pos = 0;
    for (const Entry& e : lists_[0]) pos += e.success;
    Grow(0, static_cast<int>(subset.size()), pos, 0);
    return std::move(nodes_);
  }

 private:
  struct Entry {
    double value;
    int32_t sample;
    int8_t success;
  };
  struct Split {
    int feature = -1;
    double threshold = 0;
    int left_count = 0;
    int left_pos = 0;
    double impurity = INFINITY;
  };

  bool IsLeaf(int n, int pos, int depth) const {
    return depth >= params_.max_depth || n < params_.min_samples_split || pos == 0 || pos == n;
  }
  int AddLeaf(int n, int pos) {
    nodes_.push_back({});
    nodes_.back().value = static_cast<double>(pos) / n;
    nodes_.back().count = static_cast<uint32_t>(n);
    return static_cast<int>(nodes_.size()) - 1;
  }

  // grows the node over positions [begin, end) of every list, `pos` of them successes;
  // returns its index
  int Grow(int begin, int end, int pos, int depth) {
    const int n = end - begin;
    const int index = AddLeaf(n, pos);
    if (IsLeaf(n, pos, depth)) return index;
    const Split split = BestSplit(begin, end, pos);
    // weighted Gini of the parent (up to the factor 2 dropped everywhere)
    const double parent = static_cast<double>(pos) * (n - pos) / n;
    if (split.feature < 0 || !(split.impurity < parent - 1e-12)) return index;
    nodes_[index].feature = split.feature;
    nodes_[index].threshold = split.threshold;
    const int mid = begin + split.left_count;
    const int right_pos = pos - split.left_pos;
    // children that will be leaves need no sorted lists: skip the partition
    if (IsLeaf(split.left_count, split.left_pos, depth + 1) &&
        IsLeaf(end - mid, right_pos, depth + 1)) {
      const int left = AddLeaf(split.left_count, split.left_pos);
      const int right = AddLeaf(end - mid, right_pos);
      nodes_[index].left = left;
      nodes_[index].right = right;
      return index;
    }

    // stable partition of every list's range: the left child's samples first
    for (int j = begin; j < end; ++j) {
      const Entry& e = lists_[split.feature][j];
      goes_left_[e.sample] = e.value <= split.threshold ? 1 : 0;
    }
    for (int f = 0; f < dim_; ++f) {
      auto& list = lists_[f];
      int l = begin;
      int r = 0;
      for (int j = begin; j < end; ++j) {
        // branch-free: the side is a coin flip to the predictor
        const Entry e = list[j];
        const int left = static_cast<unsigned char>(goes_left_[e.sample]);
        list[l] = e;
        scratch_[r] = e;
        l += left;
        r += 1 - left;
      }
      std::copy(scratch_.begin(), scratch_.begin() + r, list.begin() + l);
    }
    const int left = Grow(begin, mid, split.left_pos, depth + 1);
    const int right = Grow(mid, end, right_pos, depth + 1);
    nodes_[index].left = left;
    nodes_[index].right = right;
    return index;
  }

  Split BestSplit(int begin, int end, int pos) {
    const int n = end - begin;
    features_.resize(dim_);
    std::iota(features_.begin(), features_.end(), 0);
    if (params_.features_per_split > 0 && params_.features_per_split < dim_) {
      // partial Fisher-Yates: the first k entries are a uniform draw without replacement
      for (int k = 0; k < params_.features_per_split; ++k) {
        const int j = k + static_cast<int>(UniformIndex(*rng_, dim_ - k));
        std::swap(features_[k], features_[j]);
      }
      features_.resize(params_.features_per_split);
      std::sort(features_.begin(), features_.end());
    }
    Split best;
    for (int f : features_) {
      const Entry* list = lists_[f].data();
      // a constant feature cannot split
      if (!(list[begin].value < list[end - 1].value)) continue;
      int left_pos = 0;
      for (int j = begin; j < end - 1; ++j) {
        left_pos += list[j].success;
        const double v = list[j].value;
        const double next = list[j + 1].value;
        if (!(v < next)) continue;  // no threshold between equal values
        const int nl = j - begin + 1;
        const int nr = n - nl;
        const int right_pos = pos - left_pos;
        const double impurity = static_cast<double>(left_pos) * (nl - left_pos) / nl +
                                static_cast<double>(right_pos) * (nr - right_pos) / nr;
        if (impurity < best.impurity) {
          best = {f, 0.5 * (v + next), nl, left_pos, impurity};
          // the midpoint of two adjacent doubles can round up to `next`; keep it on the left
          if (!(best.threshold < next)) best.threshold = v;
        }
      }
    }
    return best;
  }

  const Dataset& data_;
  const ForestParams& params_;
  const std::vector<std::vector<int>>& presorted_;
  Rng* rng_ = nullptr;
  int dim_;
  std::vector<std::vector<Entry>> lists_;
  std::vector<char> goes_left_;
  std::vector<Entry> scratch_;
  std::vector<int> features_;
  std::vector<TreeNode> nodes_;
};

}  // namespace

std::unique_ptr<RandomForest> TrainRandomForest(const Dataset& data, const ForestParams& params) {
  BINPICK_THROW_UNLESS(data.kind == ModelKind::kRandomForest,
                       "TrainRandomForest needs an rf dataset, got " << ModelKindName(data.kind));
  data.ValidateForTraining();
  params.Validate();
  const int m = data.size();
  const int dim = static_cast<int>(data.x.cols());
  BINPICK_THROW_UNLESS(params.features_per_split <= dim,
                       "--features-per-split " << params.features_per_split << " is more than the "
                                               << dim << " features");

  // sort sample indices by each feature once; trees filter these lists
  std::vector<std::vector<int>> presorted(dim, std::vector<int>(m));
  for (int f = 0; f < dim; ++f) {
    std::iota(presorted[f].begin(), presorted[f].end(), 0);
    std::stable_sort(presorted[f].begin(), presorted[f].end(),
                     [&](int a, int b) { return data.x(a, f) < data.x(b, f); });
  }
  const int per_tree = std::clamp(static_cast<int>(std::lround(params.subsample * m)), 1, m);
  std::vector<std::vector<TreeNode>> trees;
  trees.reserve(params.num_trees);
  std::vector<int> all(m);
  TreeBuilder builder(data, params, presorted);
  for (int t = 0; t < params.num_trees; ++t) {
    // each tree has its own stream, so tree t does not depend on how others were grown
    Rng rng(SplitMix64(params.seed) ^ SplitMix64(static_cast<uint64_t>(t) + 1));
    std::iota(all.begin(), all.end(), 0);
    for (int k = 0; k < per_tree; ++k) {
      const int j = k + static_cast<int>(UniformIndex(rng, m - k));
      std::swap(all[k], all[j]);
    }
    std::vector<int> subset(all.begin(), all.begin() + per_tree);
    std::sort(subset.begin(), subset.end());
    trees.push_back(builder.Build(subset, rng));
  }
  auto model = std::make_unique<RandomForest>(data.layout, params, dim, std::move(trees));
  SetInputs(*model, data);
  return model;
}

}  // namespace binpick::core
