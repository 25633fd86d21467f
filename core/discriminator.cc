#include "core/discriminator.h"

#include <cmath>
#include <cstring>
#include <string>

#include <zlib.h>

#include "core/boosted_trees.h"
#include "core/byte_io.h"
#include "core/error.h"
#include "core/linear_svm.h"
#include "core/random_forest.h"

namespace binpick::core {

namespace {
constexpr char kMagic[8] = {'B', 'P', 'M', 'O', 'D', 'E', 'L', '\0'};
// version 1 had no threshold (each kind's default); version 2 stores it after the kind
constexpr uint32_t kFormatVersion = 2;
std::size_t HeaderBytes(uint32_t version) { return 8 + 4 + 4 + (version >= 2 ? 8 : 0) + 8; }

uint32_t Crc32(std::span<const uint8_t> bytes) {
  return static_cast<uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), bytes.data(), static_cast<uInt>(bytes.size())));
}
}  // namespace

std::string_view ModelKindName(ModelKind kind) {
  switch (kind) {
    case ModelKind::kLinearSvm:
      return "svm";
    case ModelKind::kRandomForest:
      return "rf";
    case ModelKind::kBoostedTrees:
      return "gbt";
  }
  return "unknown";
}

std::optional<ModelKind> ParseModelKind(std::string_view name) {
  if (name == "svm") return ModelKind::kLinearSvm;
  if (name == "rf") return ModelKind::kRandomForest;
  if (name == "gbt") return ModelKind::kBoostedTrees;
  return std::nullopt;
}

Eigen::VectorXd FeatureVector(ModelKind kind, const SweptVolumeFeatures& f) {
  if (kind == ModelKind::kLinearSvm) return Eigen::Vector2d(f.sum_h, f.sum_d);
  Eigen::VectorXd x(static_cast<Eigen::Index>(f.histogram.size()));
  for (std::size_t i = 0; i < f.histogram.size(); ++i)
    x[static_cast<Eigen::Index>(i)] = f.histogram[i];
  return x;
}

std::pair<int, int> Dataset::ClassCounts() const {
  int pos = 0;
  int neg = 0;
  for (int label : y) (label > 0 ? pos : neg)++;
  return {pos, neg};
}

Dataset Dataset::Subset(std::span<const int> rows) const {
  Dataset out;
  out.kind = kind;
  out.layout = layout;
  out.x.resize(static_cast<Eigen::Index>(rows.size()), x.cols());
  out.y.reserve(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    BINPICK_THROW_UNLESS(rows[r] >= 0 && rows[r] < size(),
                         "dataset row " << rows[r] << " is outside [0, " << size() << ")");
    out.x.row(static_cast<Eigen::Index>(r)) = x.row(rows[r]);
    out.y.push_back(y[rows[r]]);
  }
  return out;
}

void Dataset::ValidateForTraining() const {
  BINPICK_THROW_UNLESS(!y.empty(), "training set is empty");
  BINPICK_THROW_UNLESS(
      x.rows() == static_cast<Eigen::Index>(y.size()),
      "training set has " << x.rows() << " feature rows but " << y.size() << " labels");
  const Eigen::Index expected =
      kind == ModelKind::kLinearSvm ? 2 : static_cast<Eigen::Index>(layout.bins_y) * layout.bins_z;
  BINPICK_THROW_UNLESS(x.cols() == expected, ModelKindName(kind)
                                                 << " training set needs " << expected
                                                 << " feature columns, got " << x.cols());
  for (std::size_t i = 0; i < y.size(); ++i) {
    BINPICK_THROW_UNLESS(y[i] == 1 || y[i] == -1, "label of training row "
                                                      << i << " is " << y[i]
                                                      << "; labels are +1 or -1");
  }
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) {
      BINPICK_THROW_UNLESS(std::isfinite(x(i, j)), "training row " << i << " column " << j
                                                                   << " is not finite (" << x(i, j)
                                                                   << ")");
    }
  }
  const auto [pos, neg] = ClassCounts();
  BINPICK_THROW_UNLESS(pos > 0 && neg > 0, "training set has a single class ("
                                               << pos << " successes, " << neg
                                               << " failures); both are needed");
}

Dataset MakeDataset(ModelKind kind, const FeatureLayout& layout,
                    std::span<const SweptVolumeFeatures> features, std::span<const int> labels) {
  BINPICK_THROW_UNLESS(features.size() == labels.size(),
                       features.size() << " feature rows but " << labels.size() << " labels");
  Dataset d;
  d.kind = kind;
  d.layout = layout;
  const int dim = kind == ModelKind::kLinearSvm ? 2 : layout.bins_y * layout.bins_z;
  d.x.resize(static_cast<Eigen::Index>(features.size()), dim);
  for (std::size_t i = 0; i < features.size(); ++i) {
    BINPICK_THROW_UNLESS(
        kind == ModelKind::kLinearSvm || static_cast<int>(features[i].histogram.size()) == dim,
        "row " << i << " has a histogram of " << features[i].histogram.size()
               << " bins; the layout has " << dim);
    BINPICK_THROW_UNLESS(labels[i] == 1 || labels[i] == -1,
                         "label of row " << i << " is " << labels[i] << "; labels are +1 or -1");
    d.x.row(static_cast<Eigen::Index>(i)) = FeatureVector(kind, features[i]).transpose();
    d.y.push_back(labels[i]);
  }
  return d;
}

double DefaultThreshold(ModelKind kind) { return kind == ModelKind::kLinearSvm ? 0.0 : 0.5; }

std::unique_ptr<Discriminator> Discriminator::WithThreshold(double t) const {
  BINPICK_THROW_UNLESS(std::isfinite(t), "decision threshold " << t << " is not finite");
  std::unique_ptr<Discriminator> copy = DeserializeModel(Serialize());
  copy->threshold_ = t;
  return copy;
}

Prediction Discriminator::Predict(const SweptVolumeFeatures& f) const {
  if (kind() != ModelKind::kLinearSvm) {
    BINPICK_THROW_UNLESS(static_cast<int>(f.histogram.size()) == input_dim(),
                         "features have " << f.histogram.size() << " histogram bins; the model "
                                          << "was trained on " << input_dim());
  }
  return PredictVector(FeatureVector(kind(), f));
}

namespace internal {

std::vector<uint8_t> WrapModel(ModelKind kind, double threshold,
                               const std::vector<uint8_t>& payload) {
  ByteWriter w;
  w.PutBytes({reinterpret_cast<const uint8_t*>(kMagic), sizeof(kMagic)});
  w.Put<uint32_t>(kFormatVersion);
  w.Put<uint32_t>(static_cast<uint32_t>(kind));
  w.Put<double>(threshold);
  w.Put<uint64_t>(payload.size());
  w.PutBytes(payload);
  w.Put<uint32_t>(Crc32(w.bytes()));
  return std::move(w.bytes());
}

void PutLayout(ByteWriter& w, const FeatureLayout& layout) {
  w.Put<int32_t>(layout.bins_y);
  w.Put<int32_t>(layout.bins_z);
  w.Put(layout.bin_width_y);
  w.Put(layout.bin_width_z);
}

FeatureLayout GetLayout(ByteReader& r) {
  FeatureLayout l;
  l.bins_y = r.Get<int32_t>("layout");
  l.bins_z = r.Get<int32_t>("layout");
  l.bin_width_y = r.Get<double>("layout");
  l.bin_width_z = r.Get<double>("layout");
  if (l.bins_y < 1 || l.bins_z < 1 || l.bins_y > 1000 || l.bins_z > 1000 || !(l.bin_width_y > 0) ||
      !(l.bin_width_z > 0)) {
    throw ModelFormatError("model's feature layout is out of range");
  }
  return l;
}

}  // namespace internal

std::unique_ptr<Discriminator> DeserializeModel(std::span<const uint8_t> bytes) {
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw ModelFormatError("not a binpick model (bad magic)");
  }
  internal::ByteReader r(bytes.subspan(sizeof(kMagic)));
  const uint32_t version = r.Get<uint32_t>("format version");
  if (version != 1 && version != kFormatVersion) {
    throw ModelFormatError("model format version " + std::to_string(version) +
                           " is not supported (this binpick reads versions 1 and " +
                           std::to_string(kFormatVersion) + ")");
  }
  const uint32_t kind = r.Get<uint32_t>("model kind");
  // version 1 had none: each kind's default
  const double threshold = version >= 2 ? r.Get<double>("decision threshold")
                                        : DefaultThreshold(static_cast<ModelKind>(kind));
  const uint64_t length = r.Get<uint64_t>("payload length");
  const std::size_t header = HeaderBytes(version);
  if (bytes.size() < header + 4 || length != bytes.size() - header - 4) {
    throw ModelFormatError(
        "model is truncated or has trailing bytes: header says " + std::to_string(length) +
        " payload bytes, file holds " +
        std::to_string(bytes.size() < header + 4 ? 0 : bytes.size() - header - 4));
  }
  uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, bytes.data() + bytes.size() - 4, 4);
  if (Crc32(bytes.first(bytes.size() - 4)) != stored_crc) {
    throw ModelFormatError("model checksum mismatch: the bytes are corrupted");
  }
  if (!std::isfinite(threshold)) {
    throw ModelFormatError("model's decision threshold is not finite");
  }
  const auto payload = bytes.subspan(header, length);
  std::unique_ptr<Discriminator> model;
  switch (static_cast<ModelKind>(kind)) {
    case ModelKind::kLinearSvm:
      model = LinearSvm::FromPayload(payload);
      break;
    case ModelKind::kRandomForest:
      model = RandomForest::FromPayload(payload);
      break;
    case ModelKind::kBoostedTrees:
      model = BoostedTrees::FromPayload(payload);
      break;
    default:
      throw ModelFormatError("unknown model kind " + std::to_string(kind));
  }
  model->threshold_ = threshold;
  return model;
}

}  // namespace binpick::core
