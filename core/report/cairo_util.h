// What the report's pictures share on a cairo surface: a colour, and setting it.
#pragma once

#include <cairo.h>

namespace ddq::report {

struct Rgb {
  double r, g, b;
};

inline void SetColour(cairo_t* cr, Rgb c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

}  // namespace ddq::report
