#include "core/linear_svm.h"

#include <cmath>
#include <mutex>

#include <linear.h>

#include "core/byte_io.h"
#include "core/error.h"

namespace binpick::core {

namespace {

void SilenceLiblinear() {
  static std::once_flag once;
  std::call_once(once, [] { set_print_string_function([](const char*) {}); });
}

struct ModelDeleter {
  void operator()(model* m) const { free_and_destroy_model(&m); }
};

}  // namespace

void SvmParams::Validate() const {
  BINPICK_THROW_UNLESS(std::isfinite(c) && c > 0, "SVM C must be > 0, got " << c);
  BINPICK_THROW_UNLESS(std::isfinite(weight_success) && weight_success > 0,
                       "SVM weight_success must be > 0, got " << weight_success);
  BINPICK_THROW_UNLESS(std::isfinite(weight_failure) && weight_failure > 0,
                       "SVM weight_failure must be > 0, got " << weight_failure);
  BINPICK_THROW_UNLESS(std::isfinite(tolerance) && tolerance > 0,
                       "SVM tolerance must be > 0, got " << tolerance);
}

LinearSvm::LinearSvm(FeatureLayout layout, SvmParams params, Eigen::VectorXd mean,
                     Eigen::VectorXd scale, Eigen::VectorXd w, double b)
    : Discriminator(DefaultThreshold(ModelKind::kLinearSvm)),
      layout_(layout),
      params_(params),
      mean_(std::move(mean)),
      scale_(std::move(scale)),
      w_(std::move(w)),
      b_(b) {
  BINPICK_THROW_UNLESS(mean_.size() == w_.size() && scale_.size() == w_.size() && w_.size() > 0,
                       "SVM vectors differ in size: mean " << mean_.size() << ", scale "
                                                           << scale_.size() << ", w " << w_.size());
  BINPICK_THROW_UNLESS((scale_.array() > 0).all() && scale_.allFinite() && mean_.allFinite() &&
                           w_.allFinite() && std::isfinite(b_),
                       "SVM parameters must be finite with positive scales");
}

Prediction LinearSvm::PredictVector(const Eigen::VectorXd& x) const {
  BINPICK_THROW_UNLESS(x.size() == w_.size(),
                       "SVM expects " << w_.size() << " features, got " << x.size());
  BINPICK_THROW_UNLESS(x.allFinite(), "SVM input has a non-finite value: " << x.transpose());
  const double score = w_.dot(((x - mean_).array() / scale_.array()).matrix()) + b_;
  return Verdict(score);
}

std::pair<Eigen::VectorXd, double> LinearSvm::RawHyperplane() const {
  Eigen::VectorXd a = (w_.array() / scale_.array()).matrix();
  return {a, b_ - a.dot(mean_)};
}

std::vector<uint8_t> LinearSvm::Serialize() const {
  internal::ByteWriter w;
  internal::PutLayout(w, layout_);
  w.Put<uint32_t>(static_cast<uint32_t>(w_.size()));
  w.Put(params_.c);
  w.Put(params_.weight_success);
  w.Put(params_.weight_failure);
  w.Put(params_.tolerance);
  for (const Eigen::VectorXd* v : {&mean_, &scale_, &w_}) {
    for (Eigen::Index i = 0; i < v->size(); ++i) w.Put((*v)[i]);
  }
  w.Put(b_);
  return internal::WrapModel(*this, w.bytes());
}

std::unique_ptr<LinearSvm> LinearSvm::FromPayload(std::span<const uint8_t> payload) {
  internal::ByteReader r(payload);
  const FeatureLayout layout = internal::GetLayout(r);
  const uint32_t dim = r.Get<uint32_t>("SVM dimension");
  if (dim == 0 || dim > 4096)
    throw ModelFormatError("SVM dimension " + std::to_string(dim) + " is out of range");
  SvmParams p;
  p.c = r.Get<double>("SVM C");
  p.weight_success = r.Get<double>("SVM weight");
  p.weight_failure = r.Get<double>("SVM weight");
  p.tolerance = r.Get<double>("SVM tolerance");
  Eigen::VectorXd mean(dim), scale(dim), w(dim);
  for (Eigen::VectorXd* v : {&mean, &scale, &w}) {
    for (uint32_t i = 0; i < dim; ++i) (*v)[i] = r.Get<double>("SVM vector");
  }
  const double b = r.Get<double>("SVM bias");
  if (r.remaining() != 0) throw ModelFormatError("SVM payload has trailing bytes");
  try {
    return std::make_unique<LinearSvm>(layout, p, mean, scale, w, b);
  } catch (const std::invalid_argument& e) {
    throw ModelFormatError(std::string("SVM payload is inconsistent: ") + e.what());
  }
}

std::unique_ptr<LinearSvm> TrainLinearSvm(const Dataset& data, const SvmParams& params) {
  BINPICK_THROW_UNLESS(data.kind == ModelKind::kLinearSvm,
                       "TrainLinearSvm needs an svm dataset, got " << ModelKindName(data.kind));
  data.ValidateForTraining();
  params.Validate();
  SilenceLiblinear();
  const int m = data.size();
  const int dim = static_cast<int>(data.x.cols());

  // standardise: zero mean, unit (population) deviation; constant columns keep scale 1
  const Eigen::VectorXd mean = data.x.colwise().mean().transpose();
  Eigen::VectorXd scale(dim);
  for (int j = 0; j < dim; ++j) {
    const double var = (data.x.col(j).array() - mean[j]).square().mean();
    scale[j] = var > 1e-24 ? std::sqrt(var) : 1.0;
  }

  // liblinear problem with a bias feature of value 1 at index dim + 1
  std::vector<feature_node> nodes(static_cast<std::size_t>(m) * (dim + 2));
  std::vector<feature_node*> rows(m);
  std::vector<double> y(m);
  for (int i = 0; i < m; ++i) {
    feature_node* row = &nodes[static_cast<std::size_t>(i) * (dim + 2)];
    for (int j = 0; j < dim; ++j) row[j] = {j + 1, (data.x(i, j) - mean[j]) / scale[j]};
    row[dim] = {dim + 1, 1.0};
    row[dim + 1] = {-1, 0.0};
    rows[i] = row;
    y[i] = data.y[i];
  }
  problem prob{};
  prob.l = m;
  prob.n = dim + 1;
  prob.y = y.data();
  prob.x = rows.data();
  prob.bias = 1.0;
  int weight_label[2] = {+1, -1};
  double weight[2] = {params.weight_success, params.weight_failure};
  parameter param{};
  param.solver_type = L2R_L2LOSS_SVC;
  param.eps = params.tolerance;
  param.C = params.c;
  param.nr_weight = 2;
  param.weight_label = weight_label;
  param.weight = weight;
  param.p = 0.1;
  param.init_sol = nullptr;
  if (const char* err = check_parameter(&prob, &param)) {
    throw std::invalid_argument(std::string("liblinear rejected the SVM parameters: ") + err);
  }
  std::unique_ptr<model, ModelDeleter> trained(train(&prob, &param));
  BINPICK_DEMAND(trained != nullptr && trained->nr_class == 2);
  // liblinear's decision value favours its first label; make positive mean success
  const double sign = trained->label[0] == +1 ? 1.0 : -1.0;
  Eigen::VectorXd w(dim);
  for (int j = 0; j < dim; ++j) w[j] = sign * trained->w[j];
  const double b = sign * trained->w[dim] * prob.bias;
  auto model = std::make_unique<LinearSvm>(data.layout, params, mean, scale, w, b);
  SetInputs(*model, data);
  return model;
}

}  // namespace binpick::core
