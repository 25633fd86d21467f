#include "core/boosted_trees.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <xgboost/c_api.h>
#include <nlohmann/json.hpp>

#include "core/byte_io.h"
#include "core/error.h"

namespace binpick::core {

namespace {

// Throws XGBoost's last error when a C API call failed.
void Check(int rc, const char* what) {
  if (rc != 0) throw std::runtime_error(std::string("XGBoost ") + what + ": " + XGBGetLastError());
}

// Frees a handle when it goes out of scope.
template <typename Handle, int (*Free)(Handle)>
struct Owned {
  Handle h = nullptr;
  ~Owned() {
    if (h != nullptr) Free(h);
  }
};

// One tree of XGBoost's JSON dump, nodes by their id.
void ReadTree(const nlohmann::json& node, std::vector<BoostNode>& nodes) {
  const int id = node.at("nodeid").get<int>();
  if (id < 0 || id > 1 << 20)
    throw std::runtime_error("XGBoost dump: node id " + std::to_string(id));
  if (static_cast<int>(nodes.size()) <= id) nodes.resize(static_cast<std::size_t>(id) + 1);
  BoostNode& n = nodes[static_cast<std::size_t>(id)];
  if (node.contains("leaf")) {
    n.leaf = node["leaf"].get<double>();
    return;
  }
  n.feature = std::stoi(node.at("split").get<std::string>().substr(1));  // "f12"
  n.split = node.at("split_condition").get<float>();
  n.yes = node.at("yes").get<int>();
  n.no = node.at("no").get<int>();
  for (const nlohmann::json& child : node.at("children")) ReadTree(child, nodes);
}

}  // namespace

void BoostParams::Validate() const {
  BINPICK_THROW_UNLESS(rounds >= 1 && rounds <= 100000,
                       "boosting rounds must be in [1, 100000], got " << rounds);
  BINPICK_THROW_UNLESS(max_depth >= 1 && max_depth <= 16,
                       "boosted tree depth must be in [1, 16], got " << max_depth);
  BINPICK_THROW_UNLESS(learning_rate > 0 && learning_rate <= 1,
                       "learning rate must be in (0, 1], got " << learning_rate);
  BINPICK_THROW_UNLESS(subsample > 0 && subsample <= 1,
                       "subsample must be in (0, 1], got " << subsample);
  BINPICK_THROW_UNLESS(min_child_weight >= 0 && std::isfinite(min_child_weight),
                       "min child weight must be >= 0, got " << min_child_weight);
  BINPICK_THROW_UNLESS(l2 >= 0 && std::isfinite(l2), "L2 penalty must be >= 0, got " << l2);
}

BoostedTrees::BoostedTrees(FeatureLayout layout, BoostParams params, int input_dim,
                           std::vector<std::vector<BoostNode>> trees)
    : Discriminator(DefaultThreshold(ModelKind::kBoostedTrees)),
      layout_(layout),
      params_(params),
      input_dim_(input_dim),
      trees_(std::move(trees)) {
  BINPICK_THROW_UNLESS(input_dim_ > 0,
                       "boosted trees' input dimension must be > 0, got " << input_dim_);
  BINPICK_THROW_UNLESS(!trees_.empty(), "boosted trees need at least one tree");
  for (std::size_t t = 0; t < trees_.size(); ++t) {
    const auto& nodes = trees_[t];
    BINPICK_THROW_UNLESS(!nodes.empty(), "boosted tree " << t << " has no node");
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const BoostNode& n = nodes[i];
      BINPICK_THROW_UNLESS(std::isfinite(n.leaf) && std::isfinite(n.split),
                           "boosted tree " << t << " node " << i << " is not finite");
      if (n.feature < 0) continue;
      // children point forward inside the tree, so every walk ends on a leaf
      const auto inside = [&](int32_t c) {
        return c > static_cast<int32_t>(i) && c < static_cast<int32_t>(nodes.size());
      };
      BINPICK_THROW_UNLESS(n.feature < input_dim_ && inside(n.yes) && inside(n.no),
                           "boosted tree " << t << " node " << i << " points outside the tree");
    }
  }
}

Prediction BoostedTrees::PredictVector(const Eigen::VectorXd& x) const {
  BINPICK_THROW_UNLESS(x.size() == input_dim_,
                       "boosted trees expect " << input_dim_ << " features, got " << x.size());
  BINPICK_THROW_UNLESS(x.allFinite(), "boosted trees' input has a non-finite value");
  double margin = 0;
  for (const auto& nodes : trees_) {
    int32_t at = 0;
    while (nodes[static_cast<std::size_t>(at)].feature >= 0) {
      const BoostNode& n = nodes[static_cast<std::size_t>(at)];
      at = static_cast<float>(x[n.feature]) < n.split ? n.yes : n.no;
    }
    margin += nodes[static_cast<std::size_t>(at)].leaf;
  }
  return Verdict(1 / (1 + std::exp(-margin)));
}

std::vector<uint8_t> BoostedTrees::Serialize() const {
  internal::ByteWriter w;
  internal::PutLayout(w, layout_);
  w.Put<uint32_t>(static_cast<uint32_t>(input_dim_));
  w.Put<int32_t>(params_.rounds);
  w.Put<int32_t>(params_.max_depth);
  w.Put(params_.learning_rate);
  w.Put(params_.subsample);
  w.Put(params_.min_child_weight);
  w.Put(params_.l2);
  w.Put<uint64_t>(params_.seed);
  w.Put<uint32_t>(static_cast<uint32_t>(trees_.size()));
  for (const auto& nodes : trees_) {
    w.Put<uint32_t>(static_cast<uint32_t>(nodes.size()));
    for (const BoostNode& n : nodes) {
      w.Put(n.feature);
      w.Put(n.split);
      w.Put(n.yes);
      w.Put(n.no);
      w.Put(n.leaf);
    }
  }
  return internal::WrapModel(*this, w.bytes());
}

std::unique_ptr<BoostedTrees> BoostedTrees::FromPayload(std::span<const uint8_t> payload) {
  internal::ByteReader r(payload);
  const FeatureLayout layout = internal::GetLayout(r);
  const uint32_t dim = r.Get<uint32_t>("boosted trees' dimension");
  BoostParams p;
  p.rounds = r.Get<int32_t>("boosting params");
  p.max_depth = r.Get<int32_t>("boosting params");
  p.learning_rate = r.Get<double>("boosting params");
  p.subsample = r.Get<double>("boosting params");
  p.min_child_weight = r.Get<double>("boosting params");
  p.l2 = r.Get<double>("boosting params");
  p.seed = r.Get<uint64_t>("boosting params");
  const uint32_t num_trees = r.Get<uint32_t>("tree count");
  constexpr std::size_t kNodeBytes = 4 + 4 + 4 + 4 + 8;
  if (num_trees == 0 || num_trees > r.remaining() / (4 + kNodeBytes)) {
    throw ModelFormatError("boosted tree count " + std::to_string(num_trees) +
                           " does not fit the payload");
  }
  std::vector<std::vector<BoostNode>> trees(num_trees);
  for (auto& nodes : trees) {
    const uint32_t n = r.Get<uint32_t>("node count");
    if (n == 0 || n > r.remaining() / kNodeBytes) {
      throw ModelFormatError("boosted tree node count " + std::to_string(n) +
                             " does not fit the payload");
    }
    nodes.resize(n);
    for (BoostNode& node : nodes) {
      node.feature = r.Get<int32_t>("node");
      node.split = r.Get<float>("node");
      node.yes = r.Get<int32_t>("node");
      node.no = r.Get<int32_t>("node");
      node.leaf = r.Get<double>("node");
    }
  }
  if (r.remaining() != 0) throw ModelFormatError("boosted trees' payload has trailing bytes");
  try {
    p.Validate();
    return std::make_unique<BoostedTrees>(layout, p, static_cast<int>(dim), std::move(trees));
  } catch (const std::invalid_argument& e) {
    throw ModelFormatError(std::string("boosted trees' payload is inconsistent: ") + e.what());
  }
}

std::unique_ptr<BoostedTrees> TrainBoostedTrees(const Dataset& data, const BoostParams& params) {
  BINPICK_THROW_UNLESS(data.kind == ModelKind::kBoostedTrees,
                       "TrainBoostedTrees needs a gbt dataset, got " << ModelKindName(data.kind));
  data.ValidateForTraining();
  params.Validate();
  const auto rows = static_cast<bst_ulong>(data.x.rows());
  const auto cols = static_cast<bst_ulong>(data.x.cols());
  std::vector<float> x(rows * cols), y(rows);
  for (bst_ulong i = 0; i < rows; ++i) {
    for (bst_ulong j = 0; j < cols; ++j) {
      x[i * cols + j] =
          static_cast<float>(data.x(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)));
    }
    y[i] = data.y[i] > 0 ? 1.0f : 0.0f;
  }
  Owned<DMatrixHandle, XGDMatrixFree> matrix;
  Check(XGDMatrixCreateFromMat(x.data(), rows, cols, std::nanf(""), &matrix.h), "matrix");
  Check(XGDMatrixSetFloatInfo(matrix.h, "label", y.data(), rows), "labels");
  Owned<BoosterHandle, XGBoosterFree> booster;
  Check(XGBoosterCreate(&matrix.h, 1, &booster.h), "booster");
  const std::pair<const char*, std::string> settings[] = {
      {"objective", "binary:logistic"},
      {"tree_method", "exact"},
      {"nthread", "1"},
      {"verbosity", "0"},
      {"base_score", "0.5"},  // a margin of 0 before the first tree
      {"max_depth", std::to_string(params.max_depth)},
      {"eta", std::to_string(params.learning_rate)},
      {"subsample", std::to_string(params.subsample)},
      {"min_child_weight", std::to_string(params.min_child_weight)},
      {"lambda", std::to_string(params.l2)},
      {"seed", std::to_string(params.seed % 2147483647)},
  };
  for (const auto& [name, value] : settings) {
    Check(XGBoosterSetParam(booster.h, name, value.c_str()), name);
  }
  for (int round = 0; round < params.rounds; ++round) {
    Check(XGBoosterUpdateOneIter(booster.h, round, matrix.h), "training");
  }
  bst_ulong count = 0;
  const char** dump = nullptr;
  Check(XGBoosterDumpModelEx(booster.h, "", 0, "json", &count, &dump), "dump");
  std::vector<std::vector<BoostNode>> trees(count);
  for (bst_ulong t = 0; t < count; ++t) ReadTree(nlohmann::json::parse(dump[t]), trees[t]);
  auto model =
      std::make_unique<BoostedTrees>(data.layout, params, static_cast<int>(cols), std::move(trees));
  SetInputs(*model, data);
  return model;
}

}  // namespace binpick::core
