// Benchmarks of the core (figures in docs/performance.md). Single-threaded.
//   build/bench/binpick_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <pcl/filters/crop_box.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/features.h"
#include "core/linear_svm.h"
#include "core/random.h"
#include "core/random_forest.h"
#include "core/synthetic_scenes.h"

namespace binpick::core {
namespace {

// A 0.40 m x 0.30 m bin with nine to twelve parts, seen top-down at 1.1 mm pitch: ~100,000
// points; and 450 grasps on the parts (50 per part), tilted up to 30 degrees.
struct BinScene {
  std::vector<Eigen::Vector3f> cloud;
  std::vector<SceneBox> parts;
  std::vector<Grasp> grasps;
  std::vector<int> grasp_part;
};

const BinScene& Scene() {
  static const BinScene scene = [] {
    BinScene s;
    Rng rng(2024);
    const GripperModel gripper;
    for (int i = 0; i < 9; ++i) {
      SceneBox b;
      b.size = {UniformReal(rng, 0.05, 0.09), UniformReal(rng, 0.025, 0.045),
                UniformReal(rng, 0.02, 0.04)};
      b.X_WB = Pose::Identity();
      b.X_WB.linear() =
          Eigen::AngleAxisd(UniformReal(rng, 0, M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      b.X_WB.translation() =
          Eigen::Vector3d(UniformReal(rng, -0.15, 0.15), UniformReal(rng, -0.1, 0.1),
                          0.5 * b.size.z() + (i % 3) * 0.02);
      s.parts.push_back(b);
    }
    for (double y = -0.15; y < 0.15; y += 0.0011) {
      for (double x = -0.2; x < 0.2; x += 0.0011) {
        const double z =
            TopSurfaceHeight(s.parts, x, y).value_or(0.0) + 0.0008 * StandardNormal(rng);
        s.cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      }
    }
    for (int p = 0; p < 9; ++p) {
      for (int k = 0; k < 50; ++k) {
        const SceneBox& b = s.parts[p];
        Grasp g;
        // approach from above, tilted, closing across the part's short side
        const Eigen::Matrix3d down = (Eigen::Matrix3d() << -1, 0, 0, 0, 1, 0, 0, 0, -1).finished();
        const Eigen::Matrix3d tilt =
            (Eigen::AngleAxisd(UniformReal(rng, -0.5, 0.5), Eigen::Vector3d::UnitX()) *
             Eigen::AngleAxisd(UniformReal(rng, -0.5, 0.5), Eigen::Vector3d::UnitY()))
                .toRotationMatrix();
        g.X_WG.linear() = b.X_WB.linear() * tilt * down;
        const Eigen::Vector3d grip = b.X_WB * Eigen::Vector3d(UniformReal(rng, -0.02, 0.02), 0, 0);
        g.X_WG.translation() = grip - g.X_WG.linear().col(2) * gripper.tip_z();
        g.preshape_opening = gripper.preshape_opening;
        g.grasp_opening = std::min(b.size.y(), gripper.preshape_opening);
        s.grasps.push_back(g);
        s.grasp_part.push_back(p);
      }
    }
    return s;
  }();
  return scene;
}

void BM_CloudIndexBuild(benchmark::State& state) {
  const BinScene& s = Scene();
  for (auto _ : state) {
    CloudIndex index(s.cloud);
    benchmark::DoNotOptimize(index.indexed_size());
  }
  state.counters["points"] = static_cast<double>(s.cloud.size());
}
BENCHMARK(BM_CloudIndexBuild)->Unit(benchmark::kMillisecond);

// the features of all 450 candidates, the index built once per cloud inside the timing
void BM_Features450(benchmark::State& state) {
  const BinScene& s = Scene();
  const FeatureExtractor extractor(GripperModel{}, FeatureConfig{});
  long long points_in_volumes = 0;
  for (auto _ : state) {
    const CloudIndex index(s.cloud);
    points_in_volumes = 0;
    for (const Grasp& g : s.grasps) points_in_volumes += extractor.Compute(index, g).n;
    benchmark::DoNotOptimize(points_in_volumes);
  }
  state.counters["candidates"] = static_cast<double>(s.grasps.size());
  state.counters["points_in_volumes"] = static_cast<double>(points_in_volumes);
}
BENCHMARK(BM_Features450)->Unit(benchmark::kMillisecond);

// the same with each candidate's target part removed by exact surface distance
void BM_Features450WithTargetRemoval(benchmark::State& state) {
  const BinScene& s = Scene();
  const FeatureExtractor extractor(GripperModel{}, FeatureConfig{});
  std::vector<std::unique_ptr<TargetSurface>> surfaces;
  for (const SceneBox& b : s.parts)
    surfaces.push_back(std::make_unique<TargetSurface>(MakeBoxMesh(b.size)));
  long long removed = 0;
  for (auto _ : state) {
    const CloudIndex index(s.cloud);
    removed = 0;
    for (std::size_t i = 0; i < s.grasps.size(); ++i) {
      const int p = s.grasp_part[i];
      const TargetInstance target{surfaces[p].get(), s.parts[p].X_WB};
      removed += extractor.Compute(index, s.grasps[i], &target).removed_as_target;
    }
    benchmark::DoNotOptimize(removed);
  }
  state.counters["removed_as_target"] = static_cast<double>(removed);
}
BENCHMARK(BM_Features450WithTargetRemoval)->Unit(benchmark::kMillisecond);

// the straightforward PCL approach: a pcl::CropBox per finger sweep box per candidate over the
// whole cloud, then d and h of the cropped points
void BM_Features450PclCropBox(benchmark::State& state) {
  const BinScene& s = Scene();
  const GripperModel gripper;
  const FeatureConfig config;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : s.cloud) cloud->push_back({p.x(), p.y(), p.z()});
  long long points_in_volumes = 0;
  for (auto _ : state) {
    points_in_volumes = 0;
    for (const Grasp& g : s.grasps) {
      const SweptVolume volume(gripper, g.preshape_opening, g.grasp_opening);
      const Eigen::Affine3f X_GW(g.X_WG.inverse().matrix().cast<float>());
      std::vector<ClassifiedPoint> found;
      for (const Finger f : {Finger::kPlusY, Finger::kMinusY}) {
        std::vector<int> indices;
        for (const Box& b : {volume.approach_box(f).Inflated(volume.margin()),
                             volume.closing_box(f).Inflated(volume.margin())}) {
          pcl::CropBox<pcl::PointXYZ> crop;
          crop.setInputCloud(cloud);
          crop.setTransform(X_GW);
          crop.setMin(Eigen::Vector4f(b.lo.x(), b.lo.y(), b.lo.z(), 1));
          crop.setMax(Eigen::Vector4f(b.hi.x(), b.hi.y(), b.hi.z(), 1));
          std::vector<int> box_indices;
          crop.filter(box_indices);
          indices.insert(indices.end(), box_indices.begin(), box_indices.end());
        }
        std::sort(indices.begin(), indices.end());
        indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
        for (int i : indices) {
          const auto v = volume.Classify(g.X_WG.inverse() * s.cloud[i].cast<double>());
          if (v && v->finger == f) found.push_back({static_cast<uint32_t>(i), *v, false});
        }
      }
      points_in_volumes += FeaturesFromPoints(found, config).n;
    }
    benchmark::DoNotOptimize(points_in_volumes);
  }
  state.counters["points_in_volumes"] = static_cast<double>(points_in_volumes);
}
BENCHMARK(BM_Features450PclCropBox)->Unit(benchmark::kMillisecond);

Dataset HistogramData(int m, uint64_t seed) {
  Rng rng(seed);
  Dataset d;
  d.kind = ModelKind::kRandomForest;
  d.x.resize(m, 25);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < 25; ++j) d.x(i, j) = static_cast<double>(UniformIndex(rng, 30));
    d.y.push_back(d.x(i, 7) + d.x(i, 12) + 5 * StandardNormal(rng) < 30 ? 1 : -1);
  }
  return d;
}

void BM_ForestTrain10000x25(benchmark::State& state) {
  const Dataset d = HistogramData(10000, 1);
  for (auto _ : state) {
    auto forest = TrainRandomForest(d, ForestParams{});
    benchmark::DoNotOptimize(forest.get());
  }
}
BENCHMARK(BM_ForestTrain10000x25)->Unit(benchmark::kMillisecond);

void BM_ForestPredict450(benchmark::State& state) {
  const Dataset d = HistogramData(2000, 2);
  const auto forest = TrainRandomForest(d, ForestParams{});
  const Dataset q = HistogramData(450, 3);
  std::vector<Eigen::VectorXd> rows;
  for (int i = 0; i < q.size(); ++i) rows.push_back(q.x.row(i).transpose());
  for (auto _ : state) {
    int yes = 0;
    for (const auto& x : rows) yes += forest->PredictVector(x).success;
    benchmark::DoNotOptimize(yes);
  }
}
BENCHMARK(BM_ForestPredict450)->Unit(benchmark::kMicrosecond);

void BM_SvmTrain1000(benchmark::State& state) {
  Rng rng(4);
  Dataset d;
  d.kind = ModelKind::kLinearSvm;
  d.x.resize(1000, 2);
  for (int i = 0; i < 1000; ++i) {
    d.x(i, 0) = UniformReal(rng, 0, 5);
    d.x(i, 1) = UniformReal(rng, 0, 1);
    d.y.push_back(d.x(i, 1) + 0.1 * StandardNormal(rng) < 0.5 ? 1 : -1);
  }
  for (auto _ : state) {
    auto svm = TrainLinearSvm(d, SvmParams{});
    benchmark::DoNotOptimize(svm.get());
  }
}
BENCHMARK(BM_SvmTrain1000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace binpick::core

BENCHMARK_MAIN();
