// Line plots and histograms as standalone SVG documents (the report's figures: the paper's
// Fig. 6 overlap per frame, error per frame, the confidence histogram). No dependency beyond the
// standard library, so the figures read anywhere a browser or an image viewer does.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace meshcap {

// An axis from lo to hi with a tick every `step` (lo and hi are multiples of step).
struct AxisRange {
  double lo = 0, hi = 1, step = 0.25;
  std::vector<double> Ticks() const;
};

// The smallest range of "nice" ticks (1, 2, 2.5 or 5 times a power of ten) covering [lo, hi]
// with about `target_ticks` intervals. An empty range (lo == hi) is widened around its value;
// non-finite bounds give [0, 1].
AxisRange NiceRange(double lo, double hi, int target_ticks = 5);

struct PlotSeries {
  std::string label;      // legend text; empty = not in the legend
  std::vector<double> x;  // same length as y
  std::vector<double> y;  // NaN breaks the line (unknown values)
  std::string color = "#1f77b4";
  double stroke_width = 1.5;  // px
};

// Where the data area sits inside the picture, in SVG pixels (y down).
struct PlotLayout {
  int width = 640, height = 300;
  int margin_left = 64, margin_right = 110, margin_top = 30, margin_bottom = 46;
  double Left() const { return margin_left; }
  double Right() const { return width - margin_right; }
  double Top() const { return margin_top; }
  double Bottom() const { return height - margin_bottom; }
};

struct PlotOptions {
  std::string title;
  std::string x_label, y_label;
  PlotLayout layout;
  // Axis limits; NaN = from the data (then rounded out to nice ticks).
  double x_lo = NAN, x_hi = NAN, y_lo = NAN, y_hi = NAN;
  // x values are log10 of the quantity: ticks are labelled with 10^x ("10", "100", "1000").
  bool x_log10 = false;
};

// Maps data coordinates to SVG pixels for the given axes and layout.
struct PlotFrame {
  AxisRange x, y;
  PlotLayout layout;
  double X(double value) const;
  double Y(double value) const;
};

// The axes a line plot of `series` gets with `options` (what LinePlotSvg draws with).
PlotFrame LinePlotFrame(const std::vector<PlotSeries>& series, const PlotOptions& options);

// A complete <svg> document with width/height attributes: axes with ticks, grid, labels, one
// <polyline> per unbroken run of each series (points "x,y" with two decimals), a legend.
std::string LinePlotSvg(const std::vector<PlotSeries>& series, const PlotOptions& options);

struct Histogram {
  std::vector<double> edges;  // bins + 1, increasing
  std::vector<long long> counts;
  long long outside = 0;      // values below edges.front() or above edges.back(), not counted
};

// Equal-width bins over [lo, hi]; a value equal to hi falls in the last bin; NaN is skipped.
Histogram MakeHistogram(const std::vector<double>& values, int bins, double lo, double hi);

// Bars of `histogram`; `marker` (when finite) draws a dashed vertical line with `marker_label`.
std::string HistogramSvg(const Histogram& histogram, const PlotOptions& options,
                         double marker = NAN, const std::string& marker_label = "");

// Escapes &, <, >, " for text and attribute values.
std::string XmlEscape(const std::string& text);

}  // namespace meshcap
