// The render library: camera math and scene building without pixels; the renderer, charts and
// headless frames against golden images (a tolerance absorbs nothing but rounding: the same
// input gives the same pixels on this machine, which one test checks exactly).
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <optional>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <imgui.h>

#include "core/geometry.h"
#include "render/camera.h"
#include "render/charts.h"
#include "render/headless_ui.h"
#include "render/image.h"
#include "render/pick_scene.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "render/trial_scene.h"
#include "tests/golden.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::core::Box;
using binpick::core::Pose;
using namespace binpick::render;

// Projects a world point to normalised device coordinates.
Eigen::Vector3d Ndc(const OrbitCamera& c, double aspect, const Eigen::Vector3d& p) {
  const Eigen::Vector4f h = c.Projection(aspect) * c.View() * p.cast<float>().homogeneous();
  return (h.head<3>() / h.w()).cast<double>();
}

TEST(CameraTest, FitKeepsEveryCornerInViewForEachPreset) {
  const Box box{{-0.1, -0.07, 0}, {0.1, 0.07, 0.09}};
  for (const ViewPreset v : {ViewPreset::kTop, ViewPreset::kFront, ViewPreset::kGrasp}) {
    for (const double aspect : {4.0 / 3, 0.5, 2.0}) {
      const OrbitCamera c = OrbitCamera::Fit(box, v, aspect);
      double extreme = 0;
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d corner(i & 1 ? box.hi.x() : box.lo.x(),
                                     i & 2 ? box.hi.y() : box.lo.y(),
                                     i & 4 ? box.hi.z() : box.lo.z());
        const Eigen::Vector3d n = Ndc(c, aspect, corner);
        EXPECT_LE(std::abs(n.x()), 1.0) << ViewPresetName(v) << " aspect " << aspect;
        EXPECT_LE(std::abs(n.y()), 1.0) << ViewPresetName(v) << " aspect " << aspect;
        EXPECT_GT(n.z(), -1.0);
        EXPECT_LT(n.z(), 1.0);
        extreme = std::max({extreme, std::abs(n.x()), std::abs(n.y())});
      }
      // fitted, not merely inside: some corner is near the border (the fit leaves 4 %)
      EXPECT_GT(extreme, 0.9) << ViewPresetName(v) << " aspect " << aspect;
    }
  }
  EXPECT_THROW(OrbitCamera::Fit(Box{{1, 0, 0}, {0, 0, 0}}, ViewPreset::kTop, 1),
               std::invalid_argument);
  EXPECT_THROW(OrbitCamera::Fit(box, ViewPreset::kTop, 0), std::invalid_argument);
}

TEST(CameraTest, TopViewLooksStraightDownWithImageXAlongWorldX) {
  const OrbitCamera c = OrbitCamera::Fit(Box{{-1, -1, 0}, {1, 1, 0}}, ViewPreset::kTop, 1);
  const Eigen::Matrix3d a = c.Axes();
  EXPECT_NEAR(a.col(2).z(), -1, 1e-4);  // forward is down
  EXPECT_NEAR(a.col(0).x(), 1, 1e-12);  // right is +x
  EXPECT_GT(Ndc(c, 1, {0.5, 0, 0}).x(), 0);
  EXPECT_GT(Ndc(c, 1, {0, 0.5, 0}).y(), 0);  // +y is up in the image
}

TEST(CameraTest, OrbitClampsPitchAndPanMovesTheTargetInTheViewPlane) {
  OrbitCamera c;
  c.Orbit(0, 1e6);
  EXPECT_NEAR(c.pitch, 89.5 * std::numbers::pi / 180, 1e-12);
  c.Orbit(0, -1e6);
  EXPECT_NEAR(c.pitch, -89.5 * std::numbers::pi / 180, 1e-12);
  OrbitCamera p;
  const Eigen::Vector3d before = p.target;
  const Eigen::Vector3d forward = p.Axes().col(2);
  p.Pan(100, -40, 600);
  EXPECT_GT((p.target - before).norm(), 0);
  EXPECT_NEAR((p.target - before).dot(forward), 0, 1e-12);
  // dragging right moves the scene right: the target moves left
  EXPECT_LT((p.target - before).dot(p.Axes().col(0)), 0);
  EXPECT_THROW(p.Pan(1, 1, 0), std::invalid_argument);
}

TEST(CameraTest, ZoomKeepsThePointUnderTheCursorInPlace) {
  OrbitCamera c;
  c.target = {0.1, 0.0, 0.05};
  c.distance = 0.6;
  const double w = 800, h = 600;
  const auto [origin, dir] = c.Ray(620, 150, w, h);
  const Eigen::Vector3d under = origin + 0.55 * dir;  // a point on the cursor's ray
  const Eigen::Vector3d before = Ndc(c, w / h, under);
  c.Zoom(2, under);
  EXPECT_NEAR(c.distance, 0.6 * 0.85 * 0.85, 1e-12);
  const Eigen::Vector3d after = Ndc(c, w / h, under);
  EXPECT_NEAR(after.x(), before.x(), 1e-5);
  EXPECT_NEAR(after.y(), before.y(), 1e-5);
}

TEST(CameraTest, RayThroughTheCentreHitsTheTarget) {
  OrbitCamera c;
  c.target = {0.2, -0.1, 0.3};
  const auto [o, d] = c.Ray(399.5, 299.5, 800, 600);
  EXPECT_NEAR((o + c.distance * d - c.target).norm(), 0, 1e-9);
  EXPECT_THROW(c.Ray(0, 0, 0, 10), std::invalid_argument);
}

TEST(SceneTest, BoundsAxesAndEdges) {
  Scene s;
  EXPECT_THROW(s.Bounds(), std::invalid_argument);
  s.points.push_back({"p", {{1, 2, 3}, {-1, 0, 0}}, {}, 2});
  Pose X = Pose::Identity();
  X.translation() = Eigen::Vector3d(0, 0, 5);
  s.boxes.push_back({"b", Box{{0, 0, 0}, {1, 1, 1}}, X});
  const Box b = s.Bounds();
  EXPECT_EQ(b.lo, Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(b.hi, Eigen::Vector3d(1, 2, 6));
  EXPECT_EQ(BoxEdges(Box{{0, 0, 0}, {1, 2, 3}}, Pose::Identity()).size(), 24u);
  const LineLayer axes = AxesLayer("a", X, 0.1);
  ASSERT_EQ(axes.ends.size(), 6u);
  EXPECT_TRUE(axes.ends[5].isApprox(Eigen::Vector3f(0, 0, 5.1f)));
}

TEST(SceneTest, FeatureEdgesOfABoxAreItsTwelveEdges) {
  const auto mesh = binpick::core::MakeBoxMesh({1, 2, 3});
  EXPECT_EQ(FeatureEdges(mesh).size(), 12u);  // the faces' diagonals are left out
}

TEST(SceneTest, APickMomentShowsTheBinThePartsInItAndTheGripper) {
  binpick::render::TrialAssets assets;
  assets.part_mesh = std::make_shared<const binpick::core::TriangleMesh>(
      binpick::core::MakeBoxMesh(Eigen::Vector3d(0.03, 0.02, 0.01)));
  assets.bin = {{{-0.1, -0.1, -0.01}, {0.1, 0.1, 0}}};
  binpick::render::PickMoment m;
  m.X_WO.assign(3, binpick::core::Pose::Identity());
  m.X_WO[1].translation() = Eigen::Vector3d(0.02, 0, 0.01);
  m.shown = {true, true, false};  // part 2 set aside
  m.touched = {false, true, false};
  m.target = 0;
  m.opening = 0.03;
  const binpick::render::Scene s = binpick::render::PickMomentScene(assets, m);
  ASSERT_EQ(s.boxes.size(), 1u);
  std::vector<std::string> names;
  for (const auto& mesh : s.meshes) names.push_back(mesh.name);
  // the two parts in the bin, then the palm and both fingers
  EXPECT_EQ(names,
            (std::vector<std::string>{"target", "touched", "gripper", "gripper", "gripper"}));
  EXPECT_EQ(s.meshes[1].X_WM.matrix(), m.X_WO[1].matrix());
  m.touched.pop_back();
  EXPECT_THROW((void)binpick::render::PickMomentScene(assets, m), std::invalid_argument);
}

TEST(ChartsTest, NiceTicksAndViridis) {
  EXPECT_THAT(NiceTicks(0, 1, 5), ::testing::ElementsAre(0, 0.2, 0.4, 0.6000000000000001, 0.8, 1));
  const auto t = NiceTicks(0, 0.05, 5);
  ASSERT_GE(t.size(), 2u);
  EXPECT_NEAR(t[1] - t[0], 0.01, 1e-12);
  EXPECT_TRUE(NiceTicks(1, 1).empty());
  const Rgba lo = Viridis(0), hi = Viridis(1);
  EXPECT_NEAR(lo.r, 0.267, 1e-3);
  EXPECT_NEAR(hi.g, 0.906, 1e-3);
  EXPECT_NEAR(Viridis(-5).r, lo.r, 0);
}

TEST(ImageTest, PngRoundTripAndComparison) {
  binpick::testing::TestDir dir("binpick_image_");
  Image a = Image::Filled(7, 5, 10, 20, 30);
  a.at(3, 2)[0] = 200;
  ASSERT_TRUE(WritePng(dir.path() / "a.png", a));
  const auto b = ReadPng(dir.path() / "a.png");
  ASSERT_TRUE(b) << b.error();
  EXPECT_EQ(b.value().rgba, a.rgba);
  Image c = a;
  c.at(0, 0)[1] = 120;  // one pixel differs by 100
  const ImageDifference d = CompareImages(a, c, 32);
  EXPECT_EQ(d.max_abs, 100);
  EXPECT_NEAR(d.fraction_over, 1.0 / 35, 1e-12);
  EXPECT_NEAR(d.mean_abs, 100.0 / (35 * 4), 1e-12);
  EXPECT_THROW(CompareImages(a, Image::Filled(5, 7, 0, 0, 0)), std::invalid_argument);
  EXPECT_FALSE(ReadPng(dir.path() / "missing.png"));
  EXPECT_THROW(Image::Filled(0, 3, 0, 0, 0), std::invalid_argument);
}

// The headless UI shared by the pixel tests (one EGL context for the process).
HeadlessUi& Ui() {
  static std::unique_ptr<HeadlessUi> ui = [] {
    auto made = HeadlessUi::Create();
    if (!made) ADD_FAILURE() << "no headless rendering: " << made.error();
    return made ? std::move(made).value() : nullptr;
  }();
  if (!ui) std::abort();
  return *ui;
}

using binpick::testing::ExpectGolden;

// A red unit-ish cube on a grey floor of points, a translucent blue box beside it, axes.
Scene AnalyticScene() {
  Scene s;
  s.background = {0, 0, 0, 1};
  auto cube =
      std::make_shared<binpick::core::TriangleMesh>(binpick::core::MakeBoxMesh({0.1, 0.1, 0.1}));
  Pose X = Pose::Identity();
  X.translation() = Eigen::Vector3d(0, 0, 0.05);
  s.meshes.push_back({"cube", cube, X, {0.9f, 0.1f, 0.1f, 1}, true});
  PointLayer floor{"floor", {}, {{0.6f, 0.6f, 0.6f, 1}}, 3};
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) floor.points.emplace_back(0.02f * i, 0.02f * j, 0.f);
  s.points.push_back(floor);
  s.boxes.push_back({"glass",
                     Box{{0.08, -0.05, 0}, {0.18, 0.05, 0.1}},
                     Pose::Identity(),
                     {0.2f, 0.4f, 1.0f, 0.4f},
                     {0.5f, 0.7f, 1.0f, 1}});
  s.lines.push_back(AxesLayer("axes", Pose::Identity(), 0.15, 2));
  return s;
}

TEST(RendererTest, DrawsTheAnalyticSceneWhereTheCameraSaysAndAlwaysTheSame) {
  HeadlessUi& ui = Ui();
  const Scene s = AnalyticScene();
  const OrbitCamera top = OrbitCamera::Fit(s.Bounds(), ViewPreset::kTop, 160.0 / 120);
  const Image a = ui.renderer().Render(s, top, 160, 120);
  ASSERT_EQ(a.width, 160);
  ASSERT_EQ(a.height, 120);
  // the cube's top face projects to the image where the camera maps it (off the axes drawn
  // through its centre)
  const Eigen::Vector3d n = Ndc(top, 160.0 / 120, {-0.03, -0.03, 0.1});
  const int px = static_cast<int>((n.x() + 1) / 2 * 160),
            py = static_cast<int>((1 - n.y()) / 2 * 120);
  const uint8_t* c = a.at(px, py);
  EXPECT_GT(c[0], 120);
  EXPECT_LT(c[1], 60);
  EXPECT_LT(c[2], 60);
  // the translucent box tints what is behind it blue; a corner outside everything is background
  const Eigen::Vector3d g = Ndc(top, 160.0 / 120, {0.16, 0.04, 0.1});
  const uint8_t* glass =
      a.at(static_cast<int>((g.x() + 1) / 2 * 160), static_cast<int>((1 - g.y()) / 2 * 120));
  EXPECT_GT(glass[2], glass[0]);
  EXPECT_EQ(a.at(0, 0)[0], 0);
  EXPECT_EQ(a.at(0, 0)[3], 255);
  // the same input, the same pixels
  const Image b = ui.renderer().Render(s, top, 160, 120);
  EXPECT_EQ(a.rgba, b.rgba);
  ExpectGolden(a, "analytic_top");
  ExpectGolden(ui.renderer().Render(
                   s, OrbitCamera::Fit(s.Bounds(), ViewPreset::kFront, 160.0 / 120), 160, 120),
               "analytic_front");
  EXPECT_THROW(ui.renderer().Render(s, top, 0, 10), std::invalid_argument);
}

// A point budget draws an even, deterministic subset, each layer its share; everything else in
// the scene is drawn as before.
TEST(RendererTest, APointBudgetDrawsAnEvenSubsetOfEveryLayer) {
  HeadlessUi& ui = Ui();
  Scene s;
  s.background = {0, 0, 0, 1};
  // two layers on the square [-0.5, 0.5]^2: 80 x 80 red points on its left half, 40 x 40 green
  // ones on its right half (no two on one pixel)
  PointLayer red{"red", {}, {{1, 0, 0, 1}}, 1}, green{"green", {}, {{0, 1, 0, 1}}, 1};
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 80; ++j)
      red.points.emplace_back(-0.5f + i / 79.f * 0.48f, -0.5f + j / 79.f, 0.f);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j)
      green.points.emplace_back(0.02f + i / 39.f * 0.48f, -0.5f + j / 39.f, 0.f);
  s.points = {red, green};
  s.revision = NewSceneRevision();
  const OrbitCamera top =
      OrbitCamera::Fit(Box{{-0.5, -0.5, 0}, {0.5, 0.5, 0.001}}, ViewPreset::kTop, 1);
  // counts lit pixels by colour, in the top and the bottom half of the picture
  struct Count {
    std::array<int, 2> red{}, green{};
    int red_left = 0;  // red ones in the left quarter of the picture, the left half of the layer
    int reds() const { return red[0] + red[1]; }
    int greens() const { return green[0] + green[1]; }
  };
  auto count = [](const Image& im) {
    Count c;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) {
        const uint8_t* p = im.at(x, y);
        const size_t half = y < im.height / 2 ? 0 : 1;
        if (p[0] >= 128) {
          ++c.red[half];
          if (x < im.width / 4) ++c.red_left;
        } else if (p[1] >= 128)
          ++c.green[half];
      }
    return c;
  };
  const DrawOptions sharp{0, false};
  const Count all = count(ui.renderer().Render(s, top, 400, 400, sharp));
  // 6,400 and 1,600 points, a pixel each at most (a round 1-pixel dot misses the pixel centre
  // for about a fifth of them)
  EXPECT_GT(all.reds(), 4800);
  EXPECT_LE(all.reds(), 6400);
  EXPECT_GT(all.greens(), 1200);
  EXPECT_LE(all.greens(), 1600);
  const DrawOptions budget{1000, false};
  const Image a = ui.renderer().Render(s, top, 400, 400, budget);
  const Count some = count(a);
  // 800 red and 200 green: each layer's share of 1,000, drawn as the whole layer is
  EXPECT_NEAR(some.reds(), 800.0 * all.reds() / 6400, 40);
  EXPECT_NEAR(some.greens(), 200.0 * all.greens() / 1600, 20);
  // spread over each layer: each half of the picture holds about half of it
  EXPECT_NEAR(some.red[0], some.reds() / 2.0, 40);
  EXPECT_NEAR(some.red_left, some.reds() / 2.0, 50);
  EXPECT_NEAR(some.green[0], some.greens() / 2.0, 15);
  // the same subset every time, and a budget above the count draws everything
  EXPECT_EQ(a.rgba, ui.renderer().Render(s, top, 400, 400, budget).rgba);
  const Count over = count(ui.renderer().Render(s, top, 400, 400, DrawOptions{100000, false}));
  EXPECT_EQ(over.reds(), all.reds());
  EXPECT_EQ(over.greens(), all.greens());
  // the interactive options draw fewer points than the scene has, without multisampling
  EXPECT_LT(DrawOptions::Interactive().point_budget, 100000);
  EXPECT_FALSE(DrawOptions::Interactive().antialias);
  EXPECT_THROW(ui.renderer().Render(s, top, 10, 10, DrawOptions{-1, true}), std::invalid_argument);
  // the scene's other buffers are unaffected by the budget: an empty-points scene is the same
  // picture either way
  Scene boxes = AnalyticScene();
  boxes.points.clear();
  const OrbitCamera front = OrbitCamera::Fit(boxes.Bounds(), ViewPreset::kFront, 1);
  EXPECT_EQ(ui.renderer().Render(boxes, front, 120, 120, sharp).rgba,
            ui.renderer().Render(boxes, front, 120, 120, DrawOptions{10, false}).rgba);
}

// The renderer keeps a scene's buffers per revision: a new revision draws the new scene, and a
// scene that lost an item under the same revision (a caller's mistake) is still drawn as it is.
TEST(RendererTest, BuffersFollowTheSceneRevision) {
  HeadlessUi& ui = Ui();
  Scene s = AnalyticScene();
  s.revision = NewSceneRevision();
  const OrbitCamera front = OrbitCamera::Fit(s.Bounds(), ViewPreset::kFront, 1);
  const Image with_glass = ui.renderer().Render(s, front, 120, 120);
  EXPECT_EQ(ui.renderer().Render(s, front, 120, 120).rgba, with_glass.rgba);  // from the buffers
  Scene without = s;
  without.boxes.clear();
  without.revision = 0;  // uploaded afresh
  const Image expected = ui.renderer().Render(without, front, 120, 120);
  EXPECT_NE(expected.rgba, with_glass.rgba);
  (void)ui.renderer().Render(s, front, 120, 120);
  without.revision = s.revision;  // the same revision, one box fewer
  EXPECT_EQ(ui.renderer().Render(without, front, 120, 120).rgba, expected.rgba);
  without.revision = NewSceneRevision();
  EXPECT_EQ(ui.renderer().Render(without, front, 120, 120).rgba, expected.rgba);
}

// Drawn in steps, the picture is the one Draw makes at once, pixel for pixel; a new camera starts
// it over, and a finished picture is returned again without drawing.
TEST(RendererTest, DrawInStepsMakesTheSamePictureAsDraw) {
  HeadlessUi& ui = Ui();
  Scene s = AnalyticScene();  // 441 floor points, a cube, a translucent box, axes
  PointLayer dots{"dots", {}, {{0.2f, 0.9f, 0.3f, 1}}, 4};
  for (int i = 0; i < 50; ++i) dots.points.emplace_back(-0.1f + 0.004f * i, 0.12f, 0.02f);
  s.points.push_back(dots);
  s.revision = NewSceneRevision();
  const OrbitCamera front = OrbitCamera::Fit(s.Bounds(), ViewPreset::kFront, 160.0 / 120);
  const Image at_once = ui.renderer().Render(s, front, 160, 120);
  // 491 points, 100 a step: the start (clear, opaque meshes), five steps of points, the lines,
  // the one translucent box, the end
  int calls = 0;
  std::optional<unsigned> texture;
  while (!texture && calls < 100) {
    texture = ui.renderer().DrawInSteps(s, front, 160, 120, 100);
    ++calls;
  }
  ASSERT_TRUE(texture);
  EXPECT_EQ(calls, 9);
  EXPECT_EQ(ui.renderer().ReadBack().rgba, at_once.rgba);
  // done: the same texture at once, and the same pixels
  EXPECT_EQ(ui.renderer().DrawInSteps(s, front, 160, 120, 100), texture);
  EXPECT_EQ(ui.renderer().ReadBack().rgba, at_once.rgba);
  // another camera starts over (and an interactive Draw in between does not disturb it)
  OrbitCamera turned = front;
  turned.Orbit(30, 0);
  EXPECT_FALSE(ui.renderer().DrawInSteps(s, turned, 160, 120, 300));
  (void)ui.renderer().Draw(s, turned, 80, 60, DrawOptions::Interactive());
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(ui.renderer().DrawInSteps(s, turned, 160, 120, 300));
  ASSERT_TRUE(ui.renderer().DrawInSteps(s, turned, 160, 120, 300));
  EXPECT_EQ(ui.renderer().ReadBack().rgba, ui.renderer().Render(s, turned, 160, 120).rgba);
  // bad arguments
  EXPECT_THROW(ui.renderer().DrawInSteps(s, front, 160, 120, 0), std::invalid_argument);
  Scene unversioned = s;
  unversioned.revision = 0;
  EXPECT_THROW(ui.renderer().DrawInSteps(unversioned, front, 160, 120, 10), std::invalid_argument);
}

TEST(ChartsTest, EveryChartMatchesItsGoldenImage) {
  HeadlessUi& ui = Ui();
  HeatMapChart heat;
  heat.title = "analytic histogram";
  for (int i = 0; i < 25; ++i) heat.values.push_back(i % 7);
  const Image h = ui.Frame(
      300, 260,
      [&] {
        Draw(ImGui::GetBackgroundDrawList(), {0, 0, 300, 260}, heat);
      },
      1);
  ExpectGolden(h, "chart_heat_map");
  ConfusionChart conf{"Table I", {}};
  conf.matrix.succeeded_identified_success = 32;
  conf.matrix.succeeded_identified_failure = 1;
  conf.matrix.failed_identified_success = 13;
  conf.matrix.failed_identified_failure = 4;
  const Image c = ui.Frame(
      360, 220,
      [&] {
        Draw(ImGui::GetBackgroundDrawList(), {0, 0, 360, 220}, conf);
      },
      1);
  ExpectGolden(c, "chart_confusion");
  // the matrix's correct cells are green, the errors red
  EXPECT_GT(c.at(130, 80)[1], c.at(130, 80)[0]);
  EXPECT_GT(c.at(280, 80)[0], c.at(280, 80)[1]);
  // a learning curve and a histogram of predicted values
  LineChart curve;
  curve.title = "analytic curves";
  curve.x_label = "training picks";
  curve.y_label = "percent";
  curve.series = {{"rising", {25, 100, 400, 1000}, {60, 70, 76, 80}, {0.35f, 0.75f, 0.95f, 1}},
                  {"flat", {25, 100, 400, 1000}, {70, 70, 69, 69}, {0.95f, 0.75f, 0.25f, 1}}};
  ExpectGolden(ui.Frame(
                   420, 260,
                   [&] {
                     Draw(ImGui::GetBackgroundDrawList(), {0, 0, 420, 260}, curve);
                   },
                   1),
               "chart_lines");
  ValueHistogramChart values;
  values.title = "analytic values";
  values.x_label = "p";
  values.success_values = {0.9, 0.8, 0.85, 0.6, 0.55};
  values.failure_values = {0.1, 0.2, 0.45, 0.6};
  ExpectGolden(ui.Frame(
                   360, 220,
                   [&] {
                     Draw(ImGui::GetBackgroundDrawList(), {0, 0, 360, 220}, values);
                   },
                   1),
               "chart_values");
  curve.series[0].y.pop_back();
  EXPECT_THROW(ui.Frame(100, 100,
                        [&] {
                          Draw(ImGui::GetBackgroundDrawList(), {0, 0, 100, 100}, curve);
                        }),
               std::invalid_argument);
  heat.values.pop_back();
  EXPECT_THROW(ui.Frame(100, 100,
                        [&] {
                          Draw(ImGui::GetBackgroundDrawList(), {0, 0, 100, 100}, heat);
                        }),
               std::invalid_argument);
}

// A grasp from above whose swept volume holds known points, with a box-shaped target between
// the fingers: 7 points in a finger's volume, 5 within 3 mm of the target (removed), 10 far.
struct AnalyticTrial {
  TrialView trial;
  std::vector<Eigen::Vector3f> cloud;
  TrialAssets assets;
};

AnalyticTrial MakeAnalyticTrial() {
  AnalyticTrial a;
  const binpick::core::GripperModel g;  // the defaults: tip at z = 0.135 in G
  a.assets.gripper = g;
  a.assets.part_mesh = std::make_shared<binpick::core::TriangleMesh>(
      binpick::core::MakeBoxMesh({0.02, 0.028, 0.02}));
  Pose X_WG = Pose::Identity();
  X_WG.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_WG.translation() = Eigen::Vector3d(0, 0, 0.145);  // tips 1 cm above the floor
  Pose X_GO = Pose::Identity();
  X_GO.translation() = Eigen::Vector3d(0, 0, 0.125);
  auto& t = a.trial;
  t.id = 1;
  TrialView::PartPose pose;
  pose.X_WO = X_WG * X_GO;
  pose.X_WO_true = pose.X_WO;
  t.poses.push_back(pose);
  TrialView::Candidate cand;
  cand.grasp_W = {X_WG, 0.06, 0.03};
  cand.fate = binpick::core::CandidateFate::kChosen;
  t.candidates.push_back(cand);
  t.chosen_candidate = 0;
  t.executed_grasp = cand.grasp_W;
  for (int k = 0; k < 7; ++k)  // finger +y's closing sweep, 16 mm from the target's face
    a.cloud.push_back((X_WG * Eigen::Vector3d(-0.006 + 0.002 * k, 0.030, 0.12)).cast<float>());
  for (int k = 0; k < 5; ++k)  // 2 mm from the target's +y face, inside the volume
    a.cloud.push_back((X_WG * Eigen::Vector3d(-0.004 + 0.002 * k, 0.016, 0.12)).cast<float>());
  for (int k = 0; k < 10; ++k) a.cloud.emplace_back(0.3f, 0.3f + 0.01f * k, 0.f);
  TrialView::Segment seg;
  for (int i = 0; i < 12; ++i) seg.indices.push_back(i);
  t.segments.push_back(seg);
  return a;
}

TEST(TrialSceneTest, ClassifiesTheAnalyticCloudAndDrawsEveryLayer) {
  const AnalyticTrial a = MakeAnalyticTrial();
  TrialSceneOptions o;
  o.candidates = true;
  const TrialScene s = BuildTrialScene(a.trial, a.cloud, a.assets, o);
  EXPECT_EQ(s.inside, 7);
  EXPECT_EQ(s.target, 5);
  EXPECT_EQ(s.other, 10);
  // cloud, then the volume's points drawn again on top
  ASSERT_EQ(s.scene.points.size(), 2u);
  EXPECT_EQ(s.scene.points[1].points.size(), 12u);
  // four sweeps (approach and closing, two fingers); no bin for this trial
  EXPECT_EQ(s.scene.boxes.size(), 4u);
  int gripper = 0, poses = 0;
  for (const auto& m : s.scene.meshes) {
    gripper += m.name.rfind("gripper", 0) == 0;
    poses += m.name.find("pose") != std::string::npos;
  }
  EXPECT_EQ(gripper, 6);  // palm and two fingers, at the grasp and at the approach
  EXPECT_EQ(poses, 2);    // estimated and true
  ASSERT_TRUE(s.grasp_region);
  EXPECT_TRUE(s.grasp_region->Contains(a.trial.executed_grasp->X_WG * Eigen::Vector3d(0, 0, 0.12)));
  ASSERT_EQ(s.scene.lines.size(), 2u);  // the grasp frame, the candidates
  EXPECT_EQ(s.scene.lines[1].ends.size(), 4u);

  // by segment: the 12 segmented points take segment 0's colour, the rest are dim
  o.coloring = CloudColoring::kSegment;
  const TrialScene seg = BuildTrialScene(a.trial, a.cloud, a.assets, o);
  ASSERT_EQ(seg.scene.points.size(), 1u);
  EXPECT_FLOAT_EQ(seg.scene.points[0].colors[0].r, SegmentColor(0).r);
  EXPECT_NE(seg.scene.points[0].colors[15].r, SegmentColor(0).r);

  // either class hidden: by class, the 10 others alone, or the 12 volume points alone (the
  // cloud layer without them); by segment, the 12 segmented points, or the 10 others
  o = {};
  o.other_points = false;
  TrialScene hidden = BuildTrialScene(a.trial, a.cloud, a.assets, o);
  ASSERT_EQ(hidden.scene.points.size(), 1u);
  EXPECT_EQ(hidden.scene.points[0].points.size(), 12u);
  o = {};
  o.volume_points = false;
  hidden = BuildTrialScene(a.trial, a.cloud, a.assets, o);
  ASSERT_EQ(hidden.scene.points.size(), 1u);
  EXPECT_EQ(hidden.scene.points[0].points.size(), 10u);
  EXPECT_EQ(hidden.inside, 7);  // the counts are the trial's, whatever is shown
  for (const auto& e : TrialLegend(o)) EXPECT_NE(e.name, "in the swept volume");
  o.coloring = CloudColoring::kSegment;
  EXPECT_EQ(BuildTrialScene(a.trial, a.cloud, a.assets, o).scene.points[0].points.size(), 10u);
  o.volume_points = true;
  o.other_points = false;
  EXPECT_EQ(BuildTrialScene(a.trial, a.cloud, a.assets, o).scene.points[0].points.size(), 12u);

  // with the bin: five pieces, and the overview frames the bin
  TrialAssets with_bin = a.assets;
  with_bin.bin = {Box{{-0.1, -0.1, -0.01}, {0.1, 0.1, 0}},
                  Box{{-0.1, -0.1, 0}, {-0.09, 0.1, 0.08}}};
  const TrialScene b = BuildTrialScene(a.trial, a.cloud, with_bin, {});
  EXPECT_EQ(b.scene.boxes.size(), 6u);
  EXPECT_NEAR(b.overview.hi.z(), 0.08, 1e-12);

  // bad records are named
  AnalyticTrial bad = MakeAnalyticTrial();
  bad.trial.segments[0].indices.push_back(99);
  EXPECT_THROW(BuildTrialScene(bad.trial, bad.cloud, bad.assets, o), std::invalid_argument);
  bad = MakeAnalyticTrial();
  bad.trial.candidates[0].object = 3;
  EXPECT_THROW(BuildTrialScene(bad.trial, bad.cloud, bad.assets, {}), std::invalid_argument);
}

TEST(TrialSceneTest, TheGraspViewLooksAcrossTheClosingPlane) {
  const AnalyticTrial a = MakeAnalyticTrial();
  const TrialScene s = BuildTrialScene(a.trial, a.cloud, a.assets, {});
  const OrbitCamera c = TrialCamera(s, ViewPreset::kGrasp, 4.0 / 3);
  const Eigen::Vector3d closing = a.trial.executed_grasp->X_WG.linear().col(1);
  // the fingers lie side by side: the view direction is across the closing axis
  EXPECT_NEAR(c.Axes().col(2).dot(closing), 0, 1e-9);
  // the grasp region is in view
  for (const Eigen::Vector3d& p : {s.grasp_region->lo, s.grasp_region->hi}) {
    const Eigen::Vector3d n = Ndc(c, 4.0 / 3, p);
    EXPECT_LE(std::abs(n.x()), 1.0);
    EXPECT_LE(std::abs(n.y()), 1.0);
  }
  // without an executed grasp it falls back to the front view of the overview
  TrialView none = a.trial;
  none.executed_grasp.reset();
  none.chosen_candidate.reset();
  const TrialScene n = BuildTrialScene(none, a.cloud, a.assets, {});
  EXPECT_FALSE(n.grasp_region);
  EXPECT_EQ(n.inside + n.target, 0);
  const OrbitCamera f = TrialCamera(n, ViewPreset::kGrasp, 1);
  EXPECT_NEAR(f.pitch, 35 * std::numbers::pi / 180, 1e-12);
}

TEST(TrialSceneTest, TheAnalyticTrialSnapshotMatchesItsGoldenImage) {
  const AnalyticTrial a = MakeAnalyticTrial();
  TrialSceneOptions o;
  o.point_size_px = 4;
  const TrialScene s = BuildTrialScene(a.trial, a.cloud, a.assets, o);
  const Image im =
      Ui().renderer().Render(s.scene, TrialCamera(s, ViewPreset::kGrasp, 200.0 / 150), 200, 150);
  ExpectGolden(im, "analytic_trial_grasp");
}

}  // namespace
