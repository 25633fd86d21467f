#pragma once
/// @file
/// The 2-D charts of the GUI and of reports, drawn with Dear ImGui's draw lists (the same code
/// in a window and headless): the RF histogram as a heat map, the SVM feature plane, confusion
/// matrices in the paper's form, histograms of predicted values and learning curves. The data
/// types are plain; only the Draw functions touch ImGui.
#include <optional>
#include <string>
#include <vector>

#include "core/evaluation.h"
#include "core/features.h"
#include "render/scene.h"

struct ImDrawList;

namespace binpick::render {

/// A screen rectangle in pixels (top left x, y; width, height).
struct Rect {
  float x = 0, y = 0, w = 0, h = 0;
};

/// The random forest's histogram: b_y × b_z counts of (d, h), slot j_z · b_y + j_y.
struct HeatMapChart {
  std::string title;
  int bins_y = 5, bins_z = 5;
  double bin_width_y = 0.01, bin_width_z = 0.01;  ///< [m]
  std::vector<double> values;                     ///< bins_y · bins_z
  int decimals = 0;                               ///< of the value printed in each cell
};
/// A heat map of one trial's histogram (counts).
HeatMapChart HistogramChart(const core::SweptVolumeFeatures& f, const core::FeatureConfig& config,
                            const std::string& title);

/// One labelled trial in the (Σh, Σd) plane.
struct PlanePoint {
  double sum_h = 0, sum_d = 0;  ///< [m]
  int label = 0;                ///< +1 success, −1 failure, 0 unlabelled
};
/// The SVM feature plane: labelled trials and the model's line a_h·Σh + a_d·Σd + c = 0.
struct FeaturePlaneChart {
  std::string title;
  std::vector<PlanePoint> points;
  std::optional<std::array<double, 3>> line;  ///< (a_h, a_d, c), raw feature units
  std::optional<PlanePoint> marked;           ///< this trial, ringed
};

/// A confusion matrix in the paper's form (rows: succeeded / failed; columns: identified as
/// success / failure) with its rates beneath.
struct ConfusionChart {
  std::string title;
  core::ConfusionMatrix matrix;
};

/// A histogram of predicted values (the RF's probability or the SVM's decision value), with
/// the successes and failures stacked, and the decision threshold.
struct ValueHistogramChart {
  std::string title;
  std::string x_label;
  std::vector<double> success_values, failure_values;
  double lo = 0, hi = 1;  ///< the range binned
  int bins = 20;
  double threshold = 0.5;
};

/// Lines of y against x, with markers and a legend.
struct LineSeries {
  std::string name;
  std::vector<double> x, y;
  Rgba color;
};
struct LineChart {
  std::string title, x_label, y_label;
  std::vector<LineSeries> series;
  std::optional<std::pair<double, double>> y_range;  ///< default: fitted to the data
};

/// One series of a bar chart: a value for each of the chart's labels.
struct BarSeries {
  std::string name;
  std::vector<double> values;
  Rgba color;
};
/// Horizontal bars, one row a label, the series stacked along each bar, each row's total at
/// its end, and a legend when there are several series.
struct BarChart {
  std::string title;
  std::vector<std::string> labels;
  std::vector<BarSeries> series;
};

/// Draw one chart filling `r` of `dl` (ImGui::GetWindowDrawList() or a background list).
void Draw(ImDrawList* dl, const Rect& r, const HeatMapChart& chart);
void Draw(ImDrawList* dl, const Rect& r, const FeaturePlaneChart& chart);
void Draw(ImDrawList* dl, const Rect& r, const ConfusionChart& chart);
void Draw(ImDrawList* dl, const Rect& r, const ValueHistogramChart& chart);
void Draw(ImDrawList* dl, const Rect& r, const LineChart& chart);
void Draw(ImDrawList* dl, const Rect& r, const BarChart& chart);

/// Tick values from lo to hi at a step of 1, 2 or 5 × 10^k, about `target` of them.
std::vector<double> NiceTicks(double lo, double hi, int target = 5);
/// A perceptually ordered colour for t in [0, 1] (viridis, piecewise linear).
Rgba Viridis(double t);

}  // namespace binpick::render
