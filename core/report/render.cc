#include "core/report/render.h"

#include <cairo.h>

#include <algorithm>
#include <memory>
#include <stdexcept>

#include "core/report/cairo_util.h"

namespace ddq {
namespace {

using report::Rgb;
using report::SetColour;
// The paper's robot colours: yellow, red, blue.
constexpr Rgb kRobotColour[kNumRobots] = {{0.90, 0.72, 0.0}, {0.85, 0.1, 0.1}, {0.1, 0.25, 0.85}};

void FillObb(cairo_t* cr, const Obb& r, Rgb fill) {
  cairo_save(cr);
  cairo_translate(cr, r.center.x, r.center.y);
  cairo_rotate(cr, r.angle);
  cairo_rectangle(cr, -r.half.x, -r.half.y, 2 * r.half.x, 2 * r.half.y);
  SetColour(cr, fill);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 0.006);
  cairo_stroke(cr);
  cairo_restore(cr);
}

}  // namespace

void RenderEpisodePng(const ArenaDef& def, const Layout& layout,
                      const std::vector<std::array<Vec2, kNumRobots>>& trajectory,
                      const std::string& path, const RenderDef& render) {
  RenderRunsPng(def, layout, {{"", trajectory}}, path, render);
}

void RenderRunsPng(const ArenaDef& def, const Layout& layout,
                   const std::vector<LabelledTrajectory>& runs, const std::string& path,
                   const RenderDef& render) {
  const double ppm = render.pixels_per_metre;
  const double margin = 0.15;  // metres around the field
  const bool legend = runs.size() > 1;
  const double title_h = render.title.empty() && !legend ? 0.0 : 0.15;
  const int w = int((def.field_width + 2 * margin) * ppm);
  const int h = int((def.field_height + 2 * margin + title_h) * ppm);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h), cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> ctx(cairo_create(surface.get()),
                                                         cairo_destroy);
  cairo_t* cr = ctx.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  std::string heading = render.title;
  if (legend) {
    // The line styles, in run order: solid, dashed, dotted.
    static const char* kStyle[] = {"solid", "dashed", "dotted"};
    for (size_t k = 0; k < runs.size(); ++k)
      heading += std::string(heading.empty() ? "" : (k == 0 ? "   " : ", ")) + runs[k].label +
                 " (" + kStyle[std::min<size_t>(k, 2)] + ")";
  }
  if (!heading.empty()) {
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 0.08 * ppm);
    cairo_move_to(cr, margin * ppm, 0.12 * ppm);
    cairo_show_text(cr, heading.c_str());
  }
  // World frame: metres, y up.
  cairo_translate(cr, margin * ppm, h - margin * ppm);
  cairo_scale(cr, ppm, -ppm);

  // Field and walls.
  const double t = def.wall_thickness;
  cairo_set_source_rgb(cr, 0.35, 0.35, 0.35);
  cairo_rectangle(cr, -t, -t, def.field_width + 2 * t, def.field_height + 2 * t);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.95);
  cairo_rectangle(cr, 0, 0, def.field_width, def.field_height);
  cairo_fill(cr);

  for (const Obb& b : layout.boxes) FillObb(cr, b, {0.80, 0.65, 0.45});
  for (const Obb& o : layout.obstacles)
    if (Present(o)) FillObb(cr, o, {0.45, 0.45, 0.45});

  // Targets: numbered circles.
  for (int j = 0; j < kNumTargets; ++j) {
    const Vec2 p = layout.targets[j];
    cairo_new_path(cr);
    cairo_arc(cr, p.x, p.y, std::max(def.target_diameter / 2, 0.02), 0, 6.2831853);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 0.008);
    cairo_stroke(cr);
    cairo_save(cr);
    cairo_translate(cr, p.x + 0.04, p.y + 0.04);
    cairo_scale(cr, 1, -1);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, 0.07);
    cairo_move_to(cr, 0, 0);
    cairo_show_text(cr, std::to_string(j + 1).c_str());
    cairo_restore(cr);
  }
  // Trajectories and start squares: run 0 solid, run 1 dashed, later runs dotted.
  for (size_t k = 0; k < runs.size(); ++k) {
    const auto& trajectory = runs[k].trajectory;
    const double dashed[] = {0.04, 0.025}, dotted[] = {0.012, 0.02};
    if (k == 1) cairo_set_dash(cr, dashed, 2, 0);
    if (k >= 2) cairo_set_dash(cr, dotted, 2, 0);
    for (int i = 0; i < kNumRobots; ++i) {
      const Rgb c = kRobotColour[i];
      SetColour(cr, c);
      cairo_set_line_width(cr, k == 0 ? 0.012 : 0.009);
      cairo_new_path(cr);
      for (size_t s = 0; s < trajectory.size(); ++s) {
        const Vec2 p = trajectory[s][i];
        if (s == 0) {
          cairo_move_to(cr, p.x, p.y);
        } else {
          cairo_line_to(cr, p.x, p.y);
        }
      }
      cairo_stroke(cr);
      const Vec2 s0 = trajectory.empty() ? layout.starts[i] : trajectory.front()[i];
      const double half = def.robot_diameter / 2;
      cairo_rectangle(cr, s0.x - half, s0.y - half, 2 * half, 2 * half);
      cairo_fill(cr);
      if (!trajectory.empty()) {
        const Vec2 e = trajectory.back()[i];
        cairo_new_path(cr);
        cairo_arc(cr, e.x, e.y, k == 0 ? half : half * 0.6, 0, 6.2831853);
        cairo_fill(cr);
      }
    }
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  cairo_surface_flush(surface.get());
  const cairo_status_t st = cairo_surface_write_to_png(surface.get(), path.c_str());
  if (st != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("cannot write PNG '" + path + "': " + cairo_status_to_string(st));
}

}  // namespace ddq
