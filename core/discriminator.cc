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
// version 1 had no threshold (each kind's default); version 2 stores it after the kind;
// version 3 (written only for a model on an extra feature set) adds the set after it;
// version 4 (written only for a model with a grasp record) has the set or kNoExtraSet there,
// then the record: prior mean, prior picks, the grasp count and each grasp's picks and successes
constexpr uint32_t kFormatVersion = 2;
constexpr uint32_t kExtraFormatVersion = 3;
constexpr uint32_t kRecordFormatVersion = 4;
constexpr uint32_t kNoExtraSet = 0xffffffffu;
constexpr uint32_t kMaxRecordGrasps = 1u << 20;

uint32_t Crc32(std::span<const uint8_t> bytes) {
  return static_cast<uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), bytes.data(), static_cast<uInt>(bytes.size())));
}
}  // namespace

std::string_view ModelKindName(ModelKind kind) { return kModelKindNames.Name(kind); }

std::optional<ModelKind> ParseModelKind(std::string_view name) {
  return kModelKindNames.Parse(name);
}

Eigen::VectorXd FeatureVector(ModelKind kind, const SweptVolumeFeatures& f) {
  const std::size_t base = kind == ModelKind::kLinearSvm ? 2 : f.histogram.size();
  Eigen::VectorXd x(static_cast<Eigen::Index>(base + f.extra.size()));
  if (kind == ModelKind::kLinearSvm) {
    x[0] = f.sum_h;
    x[1] = f.sum_d;
  } else {
    for (std::size_t i = 0; i < f.histogram.size(); ++i)
      x[static_cast<Eigen::Index>(i)] = f.histogram[i];
  }
  for (std::size_t i = 0; i < f.extra.size(); ++i)
    x[static_cast<Eigen::Index>(base + i)] = f.extra[i];
  return x;
}

int InputDimension(ModelKind kind, const FeatureLayout& layout, std::optional<ExtraFeatures> extra,
                   bool grasp_record) {
  const int base = kind == ModelKind::kLinearSvm ? 2 : layout.bins_y * layout.bins_z;
  return base + (extra ? AppendedFeaturesSize(*extra) : 0) + (grasp_record ? 1 : 0);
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
  out.extra = extra;
  out.grasp_record = grasp_record;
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
  const Eigen::Index expected = InputDimension(kind, layout, extra, grasp_record.has_value());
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
                    std::span<const SweptVolumeFeatures> features, std::span<const int> labels,
                    std::optional<ExtraFeatures> extra,
                    std::optional<GraspSuccessOptions> grasp_record) {
  BINPICK_THROW_UNLESS(features.size() == labels.size(),
                       features.size() << " feature rows but " << labels.size() << " labels");
  Dataset d;
  d.kind = kind;
  d.layout = layout;
  d.extra = extra;
  const int bins = layout.bins_y * layout.bins_z;
  const int appended = extra ? AppendedFeaturesSize(*extra) : 0;
  const Eigen::Index base_columns = InputDimension(kind, layout, extra);
  d.x.resize(static_cast<Eigen::Index>(features.size()),
             InputDimension(kind, layout, extra, grasp_record.has_value()));
  for (std::size_t i = 0; i < features.size(); ++i) {
    BINPICK_THROW_UNLESS(
        kind == ModelKind::kLinearSvm || static_cast<int>(features[i].histogram.size()) == bins,
        "row " << i << " has a histogram of " << features[i].histogram.size()
               << " bins; the layout has " << bins);
    BINPICK_THROW_UNLESS(static_cast<int>(features[i].extra.size()) == appended,
                         "row " << i << " has " << features[i].extra.size() << " extra counts; "
                                << (extra ? ExtraFeaturesName(*extra) : "the paper's features")
                                << " has " << appended);
    BINPICK_THROW_UNLESS(labels[i] == 1 || labels[i] == -1,
                         "label of row " << i << " is " << labels[i] << "; labels are +1 or -1");
    d.x.row(static_cast<Eigen::Index>(i)).head(base_columns) =
        FeatureVector(kind, features[i]).transpose();
    d.y.push_back(labels[i]);
  }
  if (grasp_record) {
    std::vector<int> grasps;
    grasps.reserve(features.size());
    for (const SweptVolumeFeatures& f : features) grasps.push_back(f.grasp);
    d.grasp_record = GraspSuccessRecord::Of(grasps, d.y, grasp_record->prior_picks);
    const std::vector<double> rates = OutOfFoldGraspRates(
        grasps, d.y, grasp_record->folds, grasp_record->seed, grasp_record->prior_picks);
    for (std::size_t i = 0; i < rates.size(); ++i)
      d.x(static_cast<Eigen::Index>(i), base_columns) = rates[i];
  }
  return d;
}

Dataset MakeDatasetFor(const Discriminator& model, std::span<const SweptVolumeFeatures> features,
                       std::span<const int> labels) {
  Dataset d = MakeDataset(model.kind(), model.layout(), features, labels, model.extra_features());
  if (!model.grasp_record()) return d;
  const Eigen::Index last = d.x.cols();
  d.x.conservativeResize(Eigen::NoChange, last + 1);
  for (std::size_t i = 0; i < features.size(); ++i)
    d.x(static_cast<Eigen::Index>(i), last) = model.grasp_record()->Rate(features[i].grasp);
  d.grasp_record = model.grasp_record();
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
  const int appended = extra_ ? AppendedFeaturesSize(*extra_) : 0;
  BINPICK_THROW_UNLESS(static_cast<int>(f.extra.size()) == appended,
                       "features have "
                           << f.extra.size() << " extra counts; the model reads "
                           << (extra_ ? ExtraFeaturesName(*extra_) : "the paper's features alone")
                           << ", " << appended);
  if (kind() != ModelKind::kLinearSvm) {
    const int own = appended + (grasp_record_ ? 1 : 0);
    BINPICK_THROW_UNLESS(static_cast<int>(f.histogram.size()) + own == input_dim(),
                         "features have " << f.histogram.size() << " histogram bins; the model "
                                          << "was trained on " << input_dim() - own);
  }
  if (!grasp_record_) return PredictVector(FeatureVector(kind(), f));
  const Eigen::VectorXd base = FeatureVector(kind(), f);
  Eigen::VectorXd x(base.size() + 1);
  x << base, grasp_record_->Rate(f.grasp);
  return PredictVector(x);
}

void SetInputs(Discriminator& model, const Dataset& data) {
  BINPICK_THROW_UNLESS(
      model.input_dim() ==
          InputDimension(model.kind(), model.layout(), data.extra, data.grasp_record.has_value()),
      "a " << ModelKindName(model.kind()) << " model of input dimension " << model.input_dim()
           << " cannot read "
           << (data.extra ? ExtraFeaturesName(*data.extra) : "the paper's features")
           << (data.grasp_record ? " and a grasp record" : ""));
  model.extra_ = data.extra;
  model.grasp_record_ = data.grasp_record;
}

namespace internal {

std::vector<uint8_t> WrapModel(const Discriminator& model, const std::vector<uint8_t>& payload) {
  ByteWriter w;
  w.PutBytes({reinterpret_cast<const uint8_t*>(kMagic), sizeof(kMagic)});
  const std::optional<ExtraFeatures> extra = model.extra_features();
  const std::optional<GraspSuccessRecord>& record = model.grasp_record();
  w.Put<uint32_t>(record ? kRecordFormatVersion : extra ? kExtraFormatVersion : kFormatVersion);
  w.Put<uint32_t>(static_cast<uint32_t>(model.kind()));
  w.Put<double>(model.threshold());
  if (record) {
    w.Put<uint32_t>(extra ? static_cast<uint32_t>(*extra) : kNoExtraSet);
    w.Put<double>(record->prior_mean);
    w.Put<double>(record->prior_picks);
    w.Put<uint32_t>(static_cast<uint32_t>(record->picks.size()));
    for (std::size_t g = 0; g < record->picks.size(); ++g) {
      w.Put<int32_t>(record->picks[g]);
      w.Put<int32_t>(record->successes[g]);
    }
  } else if (extra) {
    w.Put<uint32_t>(static_cast<uint32_t>(*extra));
  }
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
  if (version < 1 || version > kRecordFormatVersion) {
    throw ModelFormatError("model format version " + std::to_string(version) +
                           " is not supported (this binpick reads versions 1 to " +
                           std::to_string(kRecordFormatVersion) + ")");
  }
  const uint32_t kind = r.Get<uint32_t>("model kind");
  // version 1 had none: each kind's default
  const double threshold = version >= 2 ? r.Get<double>("decision threshold")
                                        : DefaultThreshold(static_cast<ModelKind>(kind));
  std::optional<ExtraFeatures> extra;
  if (version >= 3) {
    const uint32_t set = r.Get<uint32_t>("extra feature set");
    const std::vector<ExtraFeatures> all = AllExtraFeatures();
    if (version >= 4 && set == kNoExtraSet) {
      // the paper's features and a grasp record
    } else if (set >= all.size() || !AppendsToPaperHistogram(all[set])) {
      throw ModelFormatError("model's extra feature set " + std::to_string(set) +
                             " is not one a model can read");
    } else {
      extra = all[set];
    }
  }
  std::optional<GraspSuccessRecord> record;
  if (version >= 4) {
    GraspSuccessRecord g;
    g.prior_mean = r.Get<double>("grasp record");
    g.prior_picks = r.Get<double>("grasp record");
    const uint32_t count = r.Get<uint32_t>("grasp record");
    if (count > kMaxRecordGrasps || count * 8ull > r.remaining()) {
      throw ModelFormatError("model's grasp record of " + std::to_string(count) +
                             " grasps is truncated or out of range");
    }
    for (uint32_t k = 0; k < count; ++k) {
      g.picks.push_back(r.Get<int32_t>("grasp record"));
      g.successes.push_back(r.Get<int32_t>("grasp record"));
    }
    try {
      g.Validate();
    } catch (const std::invalid_argument& e) {
      throw ModelFormatError(std::string("model's ") + e.what());
    }
    record = std::move(g);
  }
  const uint64_t length = r.Get<uint64_t>("payload length");
  const std::size_t header = bytes.size() - r.remaining();  // the bytes before the payload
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
  if (model->input_dim() !=
      InputDimension(model->kind(), model->layout(), extra, record.has_value())) {
    throw ModelFormatError("model's input dimension " + std::to_string(model->input_dim()) +
                           " does not fit its layout and feature set");
  }
  model->extra_ = extra;
  model->grasp_record_ = std::move(record);
  return model;
}

}  // namespace binpick::core
