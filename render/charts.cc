// Charts on ImGui draw lists.
#include "render/charts.h"

#include <imgui.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/error.h"

namespace binpick::render {
namespace {

ImU32 Col(const Rgba& c) { return ImGui::ColorConvertFloat4ToU32(ImVec4(c.r, c.g, c.b, c.a)); }
ImU32 Col(int r, int g, int b, int a = 255) { return IM_COL32(r, g, b, a); }

const ImU32 kText = IM_COL32(230, 232, 235, 255);
const ImU32 kDim = IM_COL32(150, 155, 162, 255);
const ImU32 kGrid = IM_COL32(70, 74, 80, 255);
const ImU32 kPanel = IM_COL32(32, 34, 38, 255);
const Rgba kSuccess{0.30f, 0.80f, 0.40f, 1};
const Rgba kFailure{0.92f, 0.33f, 0.30f, 1};

std::string Fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Decimals enough to tell ticks `step` apart.
int DecimalsFor(double step) {
  if (step <= 0 || !std::isfinite(step)) return 0;
  return std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 6);
}

ImVec2 TextSize(const std::string& s) { return ImGui::CalcTextSize(s.c_str()); }

void Text(ImDrawList* dl, float x, float y, ImU32 c, const std::string& s) {
  dl->AddText(ImVec2(std::round(x), std::round(y)), c, s.c_str());
}
void TextCentered(ImDrawList* dl, float cx, float y, ImU32 c, const std::string& s) {
  Text(dl, cx - TextSize(s).x / 2, y, c, s);
}
// Vertical text is not in ImGui 1.86: axis titles on the left are written horizontally above
// the axis instead.

// The plot frame of a chart: a title on top, room for tick labels left and below.
struct Frame {
  float x0, y0, x1, y1;  // plot area
  double xlo, xhi, ylo, yhi;
  float X(double v) const { return x0 + static_cast<float>((v - xlo) / (xhi - xlo)) * (x1 - x0); }
  float Y(double v) const { return y1 - static_cast<float>((v - ylo) / (yhi - ylo)) * (y1 - y0); }
};

Frame Axes(ImDrawList* dl, const Rect& r, const std::string& title, const std::string& x_label,
           const std::string& y_label, double xlo, double xhi, double ylo, double yhi,
           double x_scale = 1, double y_scale = 1) {
  const float fh = ImGui::GetFontSize();
  dl->AddRectFilled(ImVec2(r.x, r.y), ImVec2(r.x + r.w, r.y + r.h), kPanel);
  Text(dl, r.x + 8, r.y + 4, kText, title);
  if (xhi <= xlo) xhi = xlo + 1;
  if (yhi <= ylo) yhi = ylo + 1;
  const auto yticks = NiceTicks(ylo, yhi);
  const int ydec = yticks.size() > 1 ? DecimalsFor((yticks[1] - yticks[0]) * y_scale) : 0;
  float label_w = 0;
  for (double t : yticks) label_w = std::max(label_w, TextSize(Fmt(t * y_scale, ydec)).x);
  Frame f{r.x + label_w + 14,
          r.y + 2.6f * fh + 6,
          r.x + r.w - 20,
          r.y + r.h - 2.4f * fh - 6,
          xlo,
          xhi,
          ylo,
          yhi};
  Text(dl, r.x + 8, r.y + 1.3f * fh + 4, kDim, y_label);
  for (double t : yticks) {
    const float y = f.Y(t);
    dl->AddLine(ImVec2(f.x0, y), ImVec2(f.x1, y), kGrid);
    const std::string s = Fmt(t * y_scale, ydec);
    Text(dl, f.x0 - 6 - TextSize(s).x, y - fh / 2, kDim, s);
  }
  const auto xticks = NiceTicks(xlo, xhi);
  const int xdec = xticks.size() > 1 ? DecimalsFor((xticks[1] - xticks[0]) * x_scale) : 0;
  for (double t : xticks) {
    const float x = f.X(t);
    dl->AddLine(ImVec2(x, f.y0), ImVec2(x, f.y1), kGrid);
    TextCentered(dl, x, f.y1 + 4, kDim, Fmt(t * x_scale, xdec));
  }
  dl->AddRect(ImVec2(f.x0, f.y0), ImVec2(f.x1, f.y1), kDim);
  TextCentered(dl, (f.x0 + f.x1) / 2, f.y1 + fh + 8, kDim, x_label);
  return f;
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step)
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return ticks;
}

Rgba Viridis(double t) {
  static constexpr std::array<std::array<float, 3>, 6> kStops = {{{0.267f, 0.005f, 0.329f},
                                                                  {0.253f, 0.265f, 0.530f},
                                                                  {0.164f, 0.471f, 0.558f},
                                                                  {0.134f, 0.659f, 0.518f},
                                                                  {0.478f, 0.821f, 0.318f},
                                                                  {0.993f, 0.906f, 0.144f}}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (kStops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), kStops.size() - 2);
  const float u = static_cast<float>(t - static_cast<double>(i));
  const auto& a = kStops[i];
  const auto& b = kStops[i + 1];
  return {a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2]), 1};
}

HeatMapChart HistogramChart(const core::SweptVolumeFeatures& f, const core::FeatureConfig& config,
                            const std::string& title) {
  BINPICK_THROW_UNLESS(
      static_cast<int>(f.histogram.size()) == config.histogram_size(),
      "histogram has " << f.histogram.size() << " bins, the layout " << config.histogram_size());
  HeatMapChart c;
  c.title = title;
  c.bins_y = config.bins_y;
  c.bins_z = config.bins_z;
  c.bin_width_y = config.bin_width_y;
  c.bin_width_z = config.bin_width_z;
  c.values.assign(f.histogram.begin(), f.histogram.end());
  return c;
}

void Draw(ImDrawList* dl, const Rect& r, const HeatMapChart& c) {
  BINPICK_THROW_UNLESS(
      c.bins_y > 0 && c.bins_z > 0 && c.values.size() == static_cast<size_t>(c.bins_y * c.bins_z),
      "heat map of " << c.bins_y << " x " << c.bins_z << " bins has " << c.values.size()
                     << " values");
  const Frame f =
      Axes(dl, r, c.title, "d [mm] (depth into the finger volume)", "h [mm] above the finger tips",
           0, c.bins_y * c.bin_width_y, 0, c.bins_z * c.bin_width_z, 1000, 1000);
  const double vmax = std::max(1e-12, *std::max_element(c.values.begin(), c.values.end()));
  for (int jz = 0; jz < c.bins_z; ++jz)
    for (int jy = 0; jy < c.bins_y; ++jy) {
      const double v = c.values[static_cast<size_t>(jz * c.bins_y + jy)];
      const float x0 = f.X(jy * c.bin_width_y), x1 = f.X((jy + 1) * c.bin_width_y);
      const float y1 = f.Y(jz * c.bin_width_z), y0 = f.Y((jz + 1) * c.bin_width_z);
      const Rgba fill = v > 0 ? Viridis(v / vmax) : Rgba{0.16f, 0.17f, 0.19f, 1};
      dl->AddRectFilled(ImVec2(x0 + 1, y0 + 1), ImVec2(x1 - 1, y1 - 1), Col(fill));
      const std::string s = Fmt(v, c.decimals);
      const bool light = fill.r * 0.3 + fill.g * 0.59 + fill.b * 0.11 > 0.55;
      TextCentered(dl, (x0 + x1) / 2, (y0 + y1) / 2 - ImGui::GetFontSize() / 2,
                   light ? Col(20, 20, 20) : kText, s);
    }
}

void Draw(ImDrawList* dl, const Rect& r, const FeaturePlaneChart& c) {
  double xmax = 1e-3, ymax = 1e-3;
  for (const PlanePoint& p : c.points) {
    xmax = std::max(xmax, p.sum_h);
    ymax = std::max(ymax, p.sum_d);
  }
  if (c.marked) {
    xmax = std::max(xmax, c.marked->sum_h);
    ymax = std::max(ymax, c.marked->sum_d);
  }
  xmax *= 1.05;
  ymax *= 1.05;
  const Frame f = Axes(dl, r, c.title, "sum h [m]", "sum d [m]", 0, xmax, 0, ymax);
  dl->PushClipRect(ImVec2(f.x0, f.y0), ImVec2(f.x1, f.y1), true);
  // unlabelled first, then failures, then successes on top; square markers, 2 triangles each
  // (an anti-aliased dot is 22, which a software rasteriser feels with hundreds of points)
  for (const int label : {0, -1, 1})
    for (const PlanePoint& p : c.points) {
      if (p.label != label) continue;
      const ImU32 col = label > 0 ? Col(kSuccess) : label < 0 ? Col(kFailure) : kDim;
      const float x = std::round(f.X(p.sum_h)), y = std::round(f.Y(p.sum_d));
      dl->AddRectFilled(ImVec2(x - 2, y - 2), ImVec2(x + 2, y + 2), col);
    }
  if (c.line) {
    // a_h x + a_d y + c = 0, clipped to the frame by sampling its two ends
    const auto [ah, ad, k] = *c.line;
    std::vector<ImVec2> ends;
    if (std::abs(ad) > 1e-15) {
      for (const double x : {0.0, xmax}) ends.emplace_back(f.X(x), f.Y(-(ah * x + k) / ad));
    } else if (std::abs(ah) > 1e-15) {
      for (const double y : {0.0, ymax}) ends.emplace_back(f.X(-(ad * y + k) / ah), f.Y(y));
    }
    if (ends.size() == 2) dl->AddLine(ends[0], ends[1], Col(250, 210, 80), 2);
  }
  if (c.marked) {
    const ImVec2 p(f.X(c.marked->sum_h), f.Y(c.marked->sum_d));
    dl->AddCircle(p, 7, Col(255, 255, 255), 16, 2);
  }
  dl->PopClipRect();
  // legend
  const float fh = ImGui::GetFontSize();
  float lx = f.x1 - 8;
  for (const auto& [name, col] : std::vector<std::pair<std::string, ImU32>>{
           {"failure", Col(kFailure)}, {"success", Col(kSuccess)}}) {
    lx -= TextSize(name).x;
    Text(dl, lx, f.y0 + 4, kText, name);
    const float my = std::round(f.y0 + 4 + fh / 2);
    dl->AddRectFilled(ImVec2(lx - 10, my - 3), ImVec2(lx - 4, my + 3), col);
    lx -= 22;
  }
  if (c.line) {
    const std::string s = "SVM boundary";
    lx -= TextSize(s).x;
    Text(dl, lx, f.y0 + 4, kText, s);
    dl->AddLine(ImVec2(lx - 18, f.y0 + 4 + fh / 2), ImVec2(lx - 4, f.y0 + 4 + fh / 2),
                Col(250, 210, 80), 2);
  }
}

void Draw(ImDrawList* dl, const Rect& r, const ConfusionChart& c) {
  const float fh = ImGui::GetFontSize();
  dl->AddRectFilled(ImVec2(r.x, r.y), ImVec2(r.x + r.w, r.y + r.h), kPanel);
  Text(dl, r.x + 8, r.y + 4, kText, c.title);
  const core::ConfusionMatrix& m = c.matrix;
  const std::string row_names[2] = {"succeeded", "failed"};
  const std::string col_names[2] = {"identified success", "identified failure"};
  const int cells[2][2] = {{m.succeeded_identified_success, m.succeeded_identified_failure},
                           {m.failed_identified_success, m.failed_identified_failure}};
  const float label_w = TextSize("succeeded").x + 16;
  const float top = r.y + 2 * fh + 14;
  const float rates_h = 3 * (fh + 2) + 8;
  const float cw = (r.w - label_w - 16) / 2;
  const float ch = std::max(fh * 1.5f, (r.h - (top - r.y) - rates_h - 8) / 2);
  const int total = std::max(1, m.total());
  for (int j = 0; j < 2; ++j)
    TextCentered(dl, r.x + label_w + cw * (j + 0.5f), top - fh - 4, kDim, col_names[j]);
  for (int i = 0; i < 2; ++i) {
    Text(dl, r.x + 8, top + ch * (i + 0.5f) - fh / 2, kDim, row_names[i]);
    for (int j = 0; j < 2; ++j) {
      const float x0 = r.x + label_w + cw * j, y0 = top + ch * i;
      const bool correct = i == j;
      const float a = 0.25f + 0.75f * static_cast<float>(cells[i][j]) / total;
      const Rgba base = correct ? Rgba{0.20f, 0.55f, 0.30f, a} : Rgba{0.70f, 0.22f, 0.20f, a};
      dl->AddRectFilled(ImVec2(x0 + 2, y0 + 2), ImVec2(x0 + cw - 2, y0 + ch - 2), Col(base));
      TextCentered(dl, x0 + cw / 2, y0 + ch / 2 - fh / 2, kText, std::to_string(cells[i][j]));
    }
  }
  auto pct = [](std::optional<double> v) { return v ? Fmt(100 * *v, 1) + " %" : "n/a"; };
  float y = top + 2 * ch + 8;
  for (const std::string& s :
       {"success among identified success: " + pct(m.PrecisionOfPredictedSuccess()),
        "rate of predicting success: " + pct(m.RateOfPredictingSuccess()),
        "accuracy: " + pct(m.Accuracy()) + "  (" + std::to_string(m.total()) + " trials)"}) {
    Text(dl, r.x + 8, y, kText, s);
    y += fh + 2;
  }
}

void Draw(ImDrawList* dl, const Rect& r, const ValueHistogramChart& c) {
  BINPICK_THROW_UNLESS(c.bins > 0 && c.hi > c.lo, "value histogram needs bins > 0 and hi > lo, got "
                                                      << c.bins << ", " << c.lo << ", " << c.hi);
  std::vector<int> s(static_cast<size_t>(c.bins), 0), f(static_cast<size_t>(c.bins), 0);
  auto bin = [&](double v) {
    const double u = (std::clamp(v, c.lo, c.hi) - c.lo) / (c.hi - c.lo);
    return std::min(c.bins - 1, static_cast<int>(u * c.bins));
  };
  for (double v : c.success_values) ++s[static_cast<size_t>(bin(v))];
  for (double v : c.failure_values) ++f[static_cast<size_t>(bin(v))];
  int top = 1;
  for (int i = 0; i < c.bins; ++i)
    top = std::max(top, s[static_cast<size_t>(i)] + f[static_cast<size_t>(i)]);
  const Frame fr = Axes(dl, r, c.title, c.x_label, "trials", c.lo, c.hi, 0, top * 1.1);
  const double w = (c.hi - c.lo) / c.bins;
  for (int i = 0; i < c.bins; ++i) {
    const double x0 = c.lo + i * w, x1 = x0 + w;
    const int ns = s[static_cast<size_t>(i)], nf = f[static_cast<size_t>(i)];
    if (nf > 0)
      dl->AddRectFilled(ImVec2(fr.X(x0) + 1, fr.Y(nf)), ImVec2(fr.X(x1) - 1, fr.Y(0)),
                        Col(kFailure));
    if (ns > 0)
      dl->AddRectFilled(ImVec2(fr.X(x0) + 1, fr.Y(nf + ns)), ImVec2(fr.X(x1) - 1, fr.Y(nf)),
                        Col(kSuccess));
  }
  if (c.threshold >= c.lo && c.threshold <= c.hi)
    dl->AddLine(ImVec2(fr.X(c.threshold), fr.y0), ImVec2(fr.X(c.threshold), fr.y1),
                Col(250, 210, 80), 2);
  const float fh = ImGui::GetFontSize();
  float lx = fr.x0 + 8;
  for (const auto& [name, col] : std::vector<std::pair<std::string, ImU32>>{
           {"success", Col(kSuccess)}, {"failure", Col(kFailure)}}) {
    dl->AddRectFilled(ImVec2(lx, fr.y0 + 6), ImVec2(lx + 10, fr.y0 + 6 + fh - 4), col);
    Text(dl, lx + 14, fr.y0 + 4, kText, name);
    lx += 14 + TextSize(name).x + 16;
  }
}

void Draw(ImDrawList* dl, const Rect& r, const LineChart& c) {
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const LineSeries& s : c.series) {
    BINPICK_THROW_UNLESS(s.x.size() == s.y.size(), "series " << s.name << " has " << s.x.size()
                                                             << " x and " << s.y.size() << " y");
    for (size_t i = 0; i < s.x.size(); ++i) {
      xlo = std::min(xlo, s.x[i]);
      xhi = std::max(xhi, s.x[i]);
      ylo = std::min(ylo, s.y[i]);
      yhi = std::max(yhi, s.y[i]);
    }
  }
  if (!std::isfinite(xlo)) xlo = 0, xhi = 1, ylo = 0, yhi = 1;
  if (c.y_range) std::tie(ylo, yhi) = *c.y_range;
  const double pad = (yhi - ylo) * 0.05 + 1e-9;
  const float fh = ImGui::GetFontSize();
  float lw = 0;
  for (const LineSeries& s : c.series) lw = std::max(lw, TextSize(s.name).x);
  // more series than fit in a corner: the legend takes a column of its own beside the plot,
  // where it hides no line
  constexpr size_t kCornerLegend = 8;
  const bool beside = c.series.size() > kCornerLegend;
  Rect plot = r;
  if (beside) plot.w -= lw + 46;
  const Frame f = Axes(dl, plot, c.title, c.x_label, c.y_label, xlo, xhi,
                       c.y_range ? ylo : ylo - pad, c.y_range ? yhi : yhi + pad);
  dl->PushClipRect(ImVec2(f.x0 - 5, f.y0 - 5), ImVec2(f.x1 + 5, f.y1 + 5), true);
  for (const LineSeries& s : c.series) {
    const ImU32 col = Col(s.color);
    for (size_t i = 0; i + 1 < s.x.size(); ++i)
      dl->AddLine(ImVec2(f.X(s.x[i]), f.Y(s.y[i])), ImVec2(f.X(s.x[i + 1]), f.Y(s.y[i + 1])), col,
                  2);
    for (size_t i = 0; i < s.x.size(); ++i)
      dl->AddCircleFilled(ImVec2(f.X(s.x[i]), f.Y(s.y[i])), 3.5f, col, 10);
  }
  dl->PopClipRect();
  // the legend in the lower right corner (or beside the plot), on a panel of its own
  const float n = static_cast<float>(c.series.size());
  const float lx = beside ? plot.x + plot.w + 12 : f.x1 - lw - 40;
  const float ly0 = beside ? f.y0 : f.y1 - 10 - fh * n;
  const float lx1 = beside ? r.x + r.w - 4 : f.x1 - 4, ly1 = beside ? f.y0 + fh * n + 6 : f.y1 - 4;
  dl->AddRectFilled(ImVec2(lx - 6, ly0 - 4), ImVec2(lx1, ly1), IM_COL32(32, 34, 38, 230), 3);
  float ly = ly0;
  for (const LineSeries& s : c.series) {
    dl->AddLine(ImVec2(lx, ly + fh / 2), ImVec2(lx + 20, ly + fh / 2), Col(s.color), 2);
    Text(dl, lx + 26, ly, kText, s.name);
    ly += fh;
  }
}

void Draw(ImDrawList* dl, const Rect& r, const BarChart& c) {
  for (const BarSeries& s : c.series) {
    BINPICK_THROW_UNLESS(s.values.size() == c.labels.size(),
                         "bar series '" << s.name << "' has " << s.values.size() << " values for "
                                        << c.labels.size() << " labels");
  }
  const float fh = ImGui::GetFontSize();
  dl->AddRectFilled(ImVec2(r.x, r.y), ImVec2(r.x + r.w, r.y + r.h), kPanel);
  Text(dl, r.x + 8, r.y + 4, kText, c.title);
  float legend_y = r.y + 1.4f * fh + 6;
  if (c.series.size() > 1) {
    float x = r.x + 8;
    for (const BarSeries& s : c.series) {
      dl->AddRectFilled(ImVec2(x, legend_y + 3), ImVec2(x + 10, legend_y + fh - 3), Col(s.color));
      Text(dl, x + 14, legend_y, kDim, s.name);
      x += 14 + TextSize(s.name).x + 16;
    }
    legend_y += fh + 4;
  }
  std::vector<double> totals(c.labels.size(), 0.0);
  for (const BarSeries& s : c.series)
    for (size_t i = 0; i < totals.size(); ++i) totals[i] += std::max(0.0, s.values[i]);
  const double most =
      totals.empty() ? 1 : std::max(1e-12, *std::max_element(totals.begin(), totals.end()));
  float label_w = 0;
  for (const std::string& l : c.labels) label_w = std::max(label_w, TextSize(l).x);
  const float x0 = r.x + label_w + 16, x1 = r.x + r.w - 8 - TextSize("0000").x;
  const float top = legend_y + 4, bottom = r.y + r.h - 8;
  const float row = c.labels.empty() ? 0 : std::min(2.0f * fh, (bottom - top) / c.labels.size());
  for (size_t i = 0; i < c.labels.size(); ++i) {
    const float y = top + row * i;
    Text(dl, x0 - 8 - TextSize(c.labels[i]).x, y + (row - fh) / 2, kText, c.labels[i]);
    double at = 0;
    for (const BarSeries& s : c.series) {
      const double v = std::max(0.0, s.values[i]);
      const float a = x0 + static_cast<float>(at / most) * (x1 - x0);
      const float b = x0 + static_cast<float>((at + v) / most) * (x1 - x0);
      if (b > a)
        dl->AddRectFilled(ImVec2(a, y + 0.15f * row), ImVec2(b, y + 0.85f * row), Col(s.color));
      at += v;
    }
    const float end = x0 + static_cast<float>(at / most) * (x1 - x0);
    Text(dl, end + 4, y + (row - fh) / 2, kDim, Fmt(totals[i], 0));
  }
}

}  // namespace binpick::render
