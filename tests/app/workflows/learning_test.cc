// The operating point's thresholds against the model trained on all the picks (app/learning.h).
#include "app/workflows/learning.h"

#include <gtest/gtest.h>

#include <vector>

namespace binpick::app {
namespace {

// scores a row by its first entry (a linear SVM's input: Σh, Σd)
class FirstEntry final : public core::Discriminator {
 public:
  FirstEntry() : Discriminator(0) {}
  core::ModelKind kind() const override { return core::ModelKind::kLinearSvm; }
  const core::FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return 2; }
  core::Prediction PredictVector(const Eigen::VectorXd& x) const override { return Verdict(x(0)); }
  std::vector<uint8_t> Serialize() const override { return {}; }

 private:
  core::FeatureLayout layout_;
};

core::OperatingPoint At(double threshold) {
  core::OperatingPoint p;
  p.threshold = threshold;
  return p;
}

// 30 training picks scoring 0..29: the final model lets 20 or more through at thresholds up to
// 10; the folds' thresholds above that would make a model that predicts success for almost none.
TEST(ReachableCurve, KeepsTheThresholdsTheFinalModelLetsTwentyPicksThrough) {
  core::Dataset data;
  data.x.resize(30, 2);
  for (int i = 0; i < 30; ++i) {
    data.x(i, 0) = i;
    data.x(i, 1) = 0;
    data.y.push_back(i % 2 == 0 ? 1 : -1);
  }
  TrainedModel trained;
  trained.model = std::make_unique<FirstEntry>();
  trained.curve = {At(40), At(25), At(10.5), At(10), At(3), At(-1)};
  const std::vector<core::OperatingPoint> reachable = ReachableCurve(trained, data);
  ASSERT_EQ(reachable.size(), 3u);
  EXPECT_EQ(reachable[0].threshold, 10);
  EXPECT_EQ(reachable[1].threshold, 3);
  EXPECT_EQ(reachable[2].threshold, -1);
  // fewer picks than the support needs: nothing is reachable
  const core::Dataset few = data.Subset(std::vector<int>{0, 1, 2, 3, 4});
  EXPECT_TRUE(ReachableCurve(trained, few).empty());
}

}  // namespace
}  // namespace binpick::app
