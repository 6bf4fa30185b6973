#include "core/report/plot.h"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "core/report/cairo_util.h"

namespace ddq {
namespace {

using report::Rgb;
using report::SetColour;

// Ten colours that stay distinct side by side (the common "category 10" palette). Series past
// the tenth reuse them with a dash pattern.
constexpr std::array<Rgb, 10> kPalette = {{{0.122, 0.467, 0.706},
                                           {1.000, 0.498, 0.055},
                                           {0.173, 0.627, 0.173},
                                           {0.839, 0.153, 0.157},
                                           {0.580, 0.404, 0.741},
                                           {0.549, 0.337, 0.294},
                                           {0.890, 0.467, 0.761},
                                           {0.498, 0.498, 0.498},
                                           {0.737, 0.741, 0.133},
                                           {0.090, 0.745, 0.812}}};
constexpr Rgb kReferenceColour = {0.15, 0.15, 0.15};

void SetSeriesStyle(cairo_t* cr, size_t i, double scale) {
  SetColour(cr, kPalette[i % kPalette.size()]);
  cairo_set_line_width(cr, 1.8 * scale);
  if (i >= kPalette.size()) {
    const double dash[] = {2 * scale, 3 * scale};
    cairo_set_dash(cr, dash, 2, 0);
  } else {
    cairo_set_dash(cr, nullptr, 0, 0);
  }
}

void SetReferenceStyle(cairo_t* cr, double scale) {
  SetColour(cr, kReferenceColour);
  cairo_set_line_width(cr, 1.4 * scale);
  const double dash[] = {8 * scale, 5 * scale};
  cairo_set_dash(cr, dash, 2, 0);
}

double TextWidth(cairo_t* cr, const std::string& s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

// Draws `s` with its left (align 0), centre (0.5) or right (1) end at x, its baseline at y.
void ShowText(cairo_t* cr, const std::string& s, double x, double y, double align) {
  cairo_move_to(cr, x - align * TextWidth(cr, s), y);
  cairo_show_text(cr, s.c_str());
}

// Enough decimals to tell ticks `step` apart; scientific notation for very large or small.
std::string FormatTick(double v, double step) {
  if (std::abs(v) < step * 1e-6) v = 0;  // not "-0" or "1e-17"
  char buf[32];
  if (std::abs(v) >= 1e7 || step < 1e-5) {
    std::snprintf(buf, sizeof(buf), "%.6g", v);
  } else {
    const int decimals = step >= 1 ? 0 : int(std::ceil(-std::log10(step) - 1e-9));
    std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  }
  return buf;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // Widens a single value to an interval, then adds `fraction` of the width on each side.
  void Pad(double fraction) {
    if (hi - lo <= 0) {
      const double d = lo == 0 ? 1.0 : std::abs(lo) * 0.05;
      lo -= d;
      hi += d;
    }
    const double m = (hi - lo) * fraction;
    lo -= m;
    hi += m;
  }
};

struct Rect {
  double x0, y0, x1, y1;  // pixels, y down
  bool Contains(double x, double y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi))
    throw std::invalid_argument("NiceTicks: non-finite range");
  if (lo > hi) std::swap(lo, hi);
  if (hi == lo) {
    const double d = lo == 0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= d;
    hi += d;
  }
  target_count = std::max(target_count, 2);
  const double range = hi - lo;
  const int e0 = int(std::floor(std::log10(range / (target_count - 1))));

  // Each candidate step covers [lo, hi] with ticks i0..i1 (in steps); score it by how far the
  // count is from the target, plus how much it overshoots the range.
  constexpr double kEps = 1e-9;  // of a step: lo/step = 2.9999999 is 3
  double best_score = std::numeric_limits<double>::infinity();
  int best_e = 0, best_m = 1;
  double best_i0 = 0, best_i1 = 0;
  for (int e = e0 + 1; e >= e0 - 1; --e) {
    for (const int m : {5, 2, 1}) {  // larger steps first: they win ties
      const double step = m * std::pow(10.0, e);
      const double i0 = std::floor(lo / step + kEps), i1 = std::ceil(hi / step - kEps);
      const double count = i1 - i0 + 1;
      const double overshoot = ((i1 - i0) * step - range) / range;
      const double score = std::abs(count - target_count) + 2 * overshoot;
      if (score < best_score - 1e-12) {
        best_score = score;
        best_e = e;
        best_m = m;
        best_i0 = i0;
        best_i1 = i1;
      }
    }
  }
  // i * m * 10^e, dividing for negative e so 0.1-steps come out as the nearest doubles to
  // 0.1, 0.2, 0.3 rather than 3 * 0.1.
  const double p = std::pow(10.0, std::abs(best_e));
  std::vector<double> ticks;
  for (double i = best_i0; i <= best_i1 && ticks.size() < 1000; ++i) {
    double v = best_e >= 0 ? i * best_m * p : i * best_m / p;
    if (v == 0) v = 0;  // no -0
    ticks.push_back(v);
  }
  return ticks;
}

namespace {

// One plot, def.width x def.height, drawn at the context's origin. Errors name `path`.
void DrawPlot(cairo_t* cr, const std::vector<Series>& series, const PlotDef& def,
              const std::string& path) {
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error("cannot write plot '" + path + "': " + why);
  };
  // Data ranges over the finite points and reference lines.
  Range xr, yr;
  for (const Series& s : series) {
    if (!s.x.empty() && s.x.size() != s.y.size()) {
      fail("series '" + s.label + "' has " + std::to_string(s.x.size()) + " x values and " +
           std::to_string(s.y.size()) + " y values");
    }
    for (size_t i = 0; i < s.y.size(); ++i) {
      const double x = s.x.empty() ? double(i) : s.x[i];
      if (std::isfinite(x) && std::isfinite(s.y[i])) {
        xr.Add(x);
        yr.Add(s.y[i]);
      }
    }
  }
  if (!(xr.lo <= xr.hi)) fail("nothing to draw (no finite points)");
  for (const auto& [label, y] : def.hlines) {
    if (std::isfinite(y)) yr.Add(y);
  }
  xr.Pad(0.02);
  yr.Pad(0.06);

  const int w = def.width, h = def.height;
  const double scale = std::clamp(std::min(w / 1000.0, h / 640.0), 0.7, 4.0);
  const double tick_font = 13 * scale, label_font = 15 * scale, title_font = 18 * scale;
  const double pad = 10 * scale;

  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_rectangle(cr, 0, 0, w, h);
  cairo_fill(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  // Ticks: about one per 100 px across, one per 70 px up.
  std::vector<double> xt, yt;
  for (const double v : NiceTicks(xr.lo, xr.hi, std::max(3, w / 110))) {
    if (v >= xr.lo - 1e-9 * (xr.hi - xr.lo) && v <= xr.hi + 1e-9 * (xr.hi - xr.lo)) xt.push_back(v);
  }
  for (const double v : NiceTicks(yr.lo, yr.hi, std::max(3, h / 75))) {
    if (v >= yr.lo - 1e-9 * (yr.hi - yr.lo) && v <= yr.hi + 1e-9 * (yr.hi - yr.lo)) yt.push_back(v);
  }
  const double x_step = xt.size() > 1 ? xt[1] - xt[0] : xr.hi - xr.lo;
  const double y_step = yt.size() > 1 ? yt[1] - yt[0] : yr.hi - yr.lo;
  std::vector<std::string> yt_text;
  double y_text_width = 0;
  cairo_set_font_size(cr, tick_font);
  for (const double v : yt) {
    yt_text.push_back(FormatTick(v, y_step));
    y_text_width = std::max(y_text_width, TextWidth(cr, yt_text.back()));
  }

  // The plot area, inside room for the title, tick labels and axis labels.
  const double tick_len = 5 * scale;
  Rect area;
  area.x0 =
      pad + (def.y_label.empty() ? 0 : label_font + pad) + y_text_width + tick_len + 4 * scale;
  area.x1 = w - 2.5 * pad;
  area.y0 = def.title.empty() ? 2 * pad : title_font + 2 * pad;
  area.y1 =
      h - (pad + tick_font + tick_len + 6 * scale + (def.x_label.empty() ? 0 : label_font + pad));
  if (area.x1 - area.x0 < 50 || area.y1 - area.y0 < 50) fail("too small for its labels");
  const auto px = [&](double x) {
    return area.x0 + (x - xr.lo) / (xr.hi - xr.lo) * (area.x1 - area.x0);
  };
  const auto py = [&](double y) {
    return area.y1 - (y - yr.lo) / (yr.hi - yr.lo) * (area.y1 - area.y0);
  };

  // Grid.
  cairo_set_line_width(cr, 1.0);
  cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
  for (const double v : xt) {
    cairo_move_to(cr, std::round(px(v)) + 0.5, area.y0);
    cairo_line_to(cr, std::round(px(v)) + 0.5, area.y1);
  }
  for (const double v : yt) {
    cairo_move_to(cr, area.x0, std::round(py(v)) + 0.5);
    cairo_line_to(cr, area.x1, std::round(py(v)) + 0.5);
  }
  cairo_stroke(cr);

  // Reference lines, the series, then the reference labels over them, clipped to the plot area.
  cairo_save(cr);
  cairo_rectangle(cr, area.x0, area.y0, area.x1 - area.x0, area.y1 - area.y0);
  cairo_clip(cr);
  for (const auto& [label, y] : def.hlines) {
    if (!std::isfinite(y)) continue;
    SetReferenceStyle(cr, scale);
    cairo_move_to(cr, area.x0, py(y));
    cairo_line_to(cr, area.x1, py(y));
    cairo_stroke(cr);
  }
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    SetSeriesStyle(cr, k, scale);
    bool pen_down = false;
    size_t run = 0;  // finite points in the current piece of line
    double last_x = 0, last_y = 0;
    const auto end_run = [&] {
      if (run == 1) {  // a lone point between gaps: a dot, since a line would not show
        cairo_new_sub_path(cr);
        cairo_arc(cr, last_x, last_y, 2.5 * scale, 0, 2 * std::numbers::pi);
      }
      run = 0;
      pen_down = false;
    };
    cairo_new_path(cr);
    for (size_t i = 0; i < s.y.size(); ++i) {
      const double x = s.x.empty() ? double(i) : s.x[i];
      if (!std::isfinite(x) || !std::isfinite(s.y[i])) {
        end_run();
        continue;
      }
      last_x = px(x);
      last_y = py(s.y[i]);
      if (pen_down) {
        cairo_line_to(cr, last_x, last_y);
      } else {
        cairo_move_to(cr, last_x, last_y);
        pen_down = true;
      }
      ++run;
    }
    end_run();
    cairo_stroke(cr);
  }
  std::vector<Rect> occupied;  // reference labels, which the legend should not cover
  cairo_set_font_size(cr, tick_font);
  for (const auto& [label, y] : def.hlines) {
    if (!std::isfinite(y) || label.empty()) continue;
    const double tw = TextWidth(cr, label);
    // Above the line at the right end, or below it when the line is near the top.
    const double base = py(y) - 4 * scale < area.y0 + tick_font + 2 * scale
                            ? py(y) + tick_font + 3 * scale
                            : py(y) - 4 * scale;
    const double right = area.x1 - 6 * scale;
    // A white backing keeps the label readable over the curves.
    cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
    cairo_rectangle(cr, right - tw - 2 * scale, base - tick_font, tw + 4 * scale,
                    tick_font + 3 * scale);
    cairo_fill(cr);
    SetColour(cr, kReferenceColour);
    ShowText(cr, label, right, base, 1.0);
    occupied.push_back({right - tw, base - tick_font, right, base + 3 * scale});
  }
  cairo_restore(cr);
  cairo_set_dash(cr, nullptr, 0, 0);

  // Frame, ticks and their labels.
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, std::round(area.x0) + 0.5, std::round(area.y0) + 0.5,
                  std::round(area.x1) - std::round(area.x0),
                  std::round(area.y1) - std::round(area.y0));
  cairo_stroke(cr);
  cairo_set_font_size(cr, tick_font);
  for (const double v : xt) {
    const double x = std::round(px(v)) + 0.5;
    cairo_move_to(cr, x, area.y1);
    cairo_line_to(cr, x, area.y1 + tick_len);
    cairo_stroke(cr);
    ShowText(cr, FormatTick(v, x_step), x, area.y1 + tick_len + 3 * scale + tick_font, 0.5);
  }
  for (size_t i = 0; i < yt.size(); ++i) {
    const double y = std::round(py(yt[i])) + 0.5;
    cairo_move_to(cr, area.x0 - tick_len, y);
    cairo_line_to(cr, area.x0, y);
    cairo_stroke(cr);
    ShowText(cr, yt_text[i], area.x0 - tick_len - 3 * scale, y + 0.36 * tick_font, 1.0);
  }

  // Axis labels and title.
  cairo_set_font_size(cr, label_font);
  if (!def.x_label.empty()) ShowText(cr, def.x_label, (area.x0 + area.x1) / 2, h - pad, 0.5);
  if (!def.y_label.empty()) {
    cairo_save(cr);
    cairo_translate(cr, pad + label_font * 0.85, (area.y0 + area.y1) / 2);
    cairo_rotate(cr, -std::numbers::pi / 2);
    ShowText(cr, def.y_label, 0, 0, 0.5);
    cairo_restore(cr);
  }
  if (!def.title.empty()) {
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, title_font);
    ShowText(cr, def.title, (area.x0 + area.x1) / 2, pad + title_font * 0.85, 0.5);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  }

  // Legend, in whichever corner of the plot area covers the fewest data points.
  std::vector<size_t> listed;
  for (size_t k = 0; k < series.size(); ++k) {
    if (!series[k].label.empty()) listed.push_back(k);
  }
  if (!listed.empty()) {
    cairo_set_font_size(cr, tick_font);
    const double row = tick_font * 1.5, sample = 28 * scale;
    double text_w = 0;
    for (const size_t k : listed) text_w = std::max(text_w, TextWidth(cr, series[k].label));
    const double lw = pad + sample + 0.6 * pad + text_w + pad;
    const double lh = row * double(listed.size()) + pad;
    const double inset = 8 * scale;
    const Rect corners[4] = {
        {area.x1 - inset - lw, area.y0 + inset, area.x1 - inset,
         area.y0 + inset + lh},  // top right
        {area.x1 - inset - lw, area.y1 - inset - lh, area.x1 - inset,
         area.y1 - inset},  // bottom right
        {area.x0 + inset, area.y0 + inset, area.x0 + inset + lw, area.y0 + inset + lh},  // top left
        {area.x0 + inset, area.y1 - inset - lh, area.x0 + inset + lw,
         area.y1 - inset}};  // bottom left
    size_t cost[4] = {0, 0, 0, 0};
    for (int c = 0; c < 4; ++c) {
      for (const Rect& o : occupied) {
        if (o.x0 < corners[c].x1 && o.x1 > corners[c].x0 && o.y0 < corners[c].y1 &&
            o.y1 > corners[c].y0) {
          cost[c] += 1000000;  // never hide a reference label
        }
      }
    }
    // Samples along every segment, about every 4 px, so sparse lines count too.
    for (const Series& s : series) {
      double prev_x = 0, prev_y = 0;
      bool have_prev = false;
      for (size_t i = 0; i < s.y.size(); ++i) {
        const double xv = s.x.empty() ? double(i) : s.x[i];
        if (!std::isfinite(xv) || !std::isfinite(s.y[i])) {
          have_prev = false;
          continue;
        }
        const double x = px(xv), y = py(s.y[i]);
        const int n =
            have_prev ? std::clamp(int(std::hypot(x - prev_x, y - prev_y) / 4), 1, 500) : 1;
        for (int j = 1; j <= n; ++j) {
          const double t = double(j) / n;
          const double sx = have_prev ? prev_x + t * (x - prev_x) : x;
          const double sy = have_prev ? prev_y + t * (y - prev_y) : y;
          for (int c = 0; c < 4; ++c) cost[c] += corners[c].Contains(sx, sy);
        }
        prev_x = x;
        prev_y = y;
        have_prev = true;
      }
    }
    const Rect& box = corners[std::min_element(cost, cost + 4) - cost];  // ties: first listed
    cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
    cairo_rectangle(cr, box.x0, box.y0, lw, lh);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
    cairo_set_line_width(cr, 1.0);
    cairo_stroke(cr);
    for (size_t r = 0; r < listed.size(); ++r) {
      const double y = box.y0 + pad / 2 + row * (double(r) + 0.5);
      SetSeriesStyle(cr, listed[r], scale);
      cairo_move_to(cr, box.x0 + pad, y);
      cairo_line_to(cr, box.x0 + pad + sample, y);
      cairo_stroke(cr);
      cairo_set_dash(cr, nullptr, 0, 0);
      cairo_set_source_rgb(cr, 0, 0, 0);
      ShowText(cr, series[listed[r]].label, box.x0 + pad + sample + 0.6 * pad, y + 0.36 * tick_font,
               0.0);
    }
  }
}

}  // namespace

void WriteLinePlotPng(const std::string& path, const std::vector<Series>& series,
                      const PlotDef& def) {
  WriteStackedPlotsPng(path, {{series, def}});
}

void WriteStackedPlotsPng(const std::string& path, const std::vector<Panel>& panels) {
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error("cannot write plot '" + path + "': " + why);
  };
  if (panels.empty()) fail("no plots to draw");
  int w = 0, h = 0;
  for (const Panel& p : panels) {
    if (p.def.width < 200 || p.def.width > 10000 || p.def.height < 200 || p.def.height > 10000)
      fail("size " + std::to_string(p.def.width) + "x" + std::to_string(p.def.height) +
           " is outside [200, 10000] pixels");
    w = std::max(w, p.def.width);
    h += p.def.height;
  }
  if (h > 10000) fail("the plots are " + std::to_string(h) + " pixels high in all; at most 10000");
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h), cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    fail(cairo_status_to_string(cairo_surface_status(surface.get())));
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> ctx(cairo_create(surface.get()),
                                                         cairo_destroy);
  cairo_t* cr = ctx.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  double top = 0;
  for (const Panel& p : panels) {
    cairo_save(cr);
    cairo_translate(cr, 0, top);
    DrawPlot(cr, p.series, p.def, path);
    cairo_restore(cr);
    top += p.def.height;
  }
  cairo_surface_flush(surface.get());
  const cairo_status_t st = cairo_surface_write_to_png(surface.get(), path.c_str());
  if (st != CAIRO_STATUS_SUCCESS) fail(cairo_status_to_string(st));
}

}  // namespace ddq
