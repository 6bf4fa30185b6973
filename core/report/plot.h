// Line plots as PNG (cairo), for the study's figures, e.g. the paper's Fig. 13: reward against
// episodes for several runs on one plot, with a dashed horizontal reference line.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace ddq {

struct Series {
  std::string label;      // legend text; a series with an empty label is drawn but not listed
  std::vector<double> x;  // empty: 0, 1, 2, ... (one per y); otherwise exactly as many as y
  std::vector<double> y;  // a non-finite x or y leaves a gap in the line
};

struct PlotDef {
  std::string title, x_label, y_label;
  int width = 1000, height = 640;                      // pixels, each in [200, 10000]
  std::vector<std::pair<std::string, double>> hlines;  // label, y: dashed reference lines
};

// Draws every series (distinct colours, a legend in the emptiest corner), the reference lines
// with their labels, and axes with round tick values over the data's range plus a small margin
// (the reference lines count as data). Throws std::runtime_error naming `path` when there is no
// finite point to draw, a series has x and y of different sizes, the size is out of range, or
// the PNG cannot be written.
void WriteLinePlotPng(const std::string& path, const std::vector<Series>& series,
                      const PlotDef& def);

// One plot of a stacked picture.
struct Panel {
  std::vector<Series> series;
  PlotDef def;
};
// The panels one under another in one PNG, as wide as the widest (e.g. reward above achievement
// against the same episodes). The same errors as WriteLinePlotPng, and one when there are no
// panels or they are more than 10000 pixels high in all.
void WriteStackedPlotsPng(const std::string& path, const std::vector<Panel>& panels);

// Round tick values, a step of 1, 2 or 5 x 10^k, from the last multiple of the step <= lo to the
// first >= hi, about `target_count` (>= 2) of them. lo > hi are swapped; lo == hi is widened.
// Non-finite bounds throw std::invalid_argument.
std::vector<double> NiceTicks(double lo, double hi, int target_count);

}  // namespace ddq
