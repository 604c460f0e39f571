#include "report/svg_plot.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <sstream>

namespace meshcap {

namespace {

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

// Decimals that show every tick of `step` exactly (0.25 needs 2, 5 needs 0).
int TickDecimals(double step) {
  for (int d = 0; d < 8; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (std::abs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) return d;
  }
  return 8;
}

// 10^exponent for a log axis: whole numbers as such, others with 3 significant digits.
std::string PowerOfTen(double exponent) {
  const double value = std::pow(10.0, exponent);
  if (value >= 1 && std::abs(value - std::round(value)) < 1e-6 * value) return Fixed(value, 0);
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

std::string Text(double x, double y, const std::string& text, const char* anchor,
                 int size = 12, const char* extra = "") {
  std::ostringstream out;
  out << "<text x=\"" << Fixed(x, 2) << "\" y=\"" << Fixed(y, 2) << "\" font-size=\"" << size
      << "\" text-anchor=\"" << anchor << "\"" << extra << ">" << XmlEscape(text) << "</text>\n";
  return out.str();
}

// Header, background, title, grid, ticks, axis labels: what every plot shares.
std::string Axes(const PlotFrame& frame, const PlotOptions& options) {
  const PlotLayout& l = frame.layout;
  std::ostringstream out;
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << l.width << "\" height=\""
      << l.height << "\" viewBox=\"0 0 " << l.width << " " << l.height
      << "\" font-family=\"sans-serif\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!options.title.empty())
    out << Text(l.width / 2.0, 18, options.title, "middle", 14, " font-weight=\"bold\"");
  const int x_decimals = TickDecimals(frame.x.step), y_decimals = TickDecimals(frame.y.step);
  out << "<g stroke=\"#dddddd\" stroke-width=\"1\">\n";
  for (double t : frame.y.Ticks())
    out << "<line x1=\"" << Fixed(l.Left(), 2) << "\" y1=\"" << Fixed(frame.Y(t), 2)
        << "\" x2=\"" << Fixed(l.Right(), 2) << "\" y2=\"" << Fixed(frame.Y(t), 2) << "\"/>\n";
  for (double t : frame.x.Ticks())
    out << "<line x1=\"" << Fixed(frame.X(t), 2) << "\" y1=\"" << Fixed(l.Top(), 2)
        << "\" x2=\"" << Fixed(frame.X(t), 2) << "\" y2=\"" << Fixed(l.Bottom(), 2) << "\"/>\n";
  out << "</g>\n<rect x=\"" << l.Left() << "\" y=\"" << l.Top() << "\" width=\""
      << l.Right() - l.Left() << "\" height=\"" << l.Bottom() - l.Top()
      << "\" fill=\"none\" stroke=\"#333333\"/>\n";
  for (double t : frame.y.Ticks())
    out << Text(l.Left() - 6, frame.Y(t) + 4, Fixed(t, y_decimals), "end", 11);
  for (double t : frame.x.Ticks())
    out << Text(frame.X(t), l.Bottom() + 16,
                options.x_log10 ? PowerOfTen(t) : Fixed(t, x_decimals), "middle", 11);
  if (!options.x_label.empty())
    out << Text((l.Left() + l.Right()) / 2, l.height - 8, options.x_label, "middle");
  if (!options.y_label.empty()) {
    const double cx = 14, cy = (l.Top() + l.Bottom()) / 2;
    out << "<text x=\"" << cx << "\" y=\"" << Fixed(cy, 2) << "\" font-size=\"12\" "
        << "text-anchor=\"middle\" transform=\"rotate(-90 " << cx << " " << Fixed(cy, 2) << ")\">"
        << XmlEscape(options.y_label) << "</text>\n";
  }
  return out.str();
}

void Extent(const std::vector<double>& values, double* lo, double* hi) {
  for (double v : values)
    if (std::isfinite(v)) *lo = std::min(*lo, v), *hi = std::max(*hi, v);
}

AxisRange AxisFor(double data_lo, double data_hi, double fixed_lo, double fixed_hi) {
  if (std::isfinite(fixed_lo) && std::isfinite(fixed_hi) && fixed_hi > fixed_lo) {
    AxisRange nice = NiceRange(fixed_lo, fixed_hi);
    // Keep the requested limits exactly; ticks inside them.
    nice.lo = fixed_lo, nice.hi = fixed_hi;
    return nice;
  }
  const double lo = std::isfinite(fixed_lo) ? fixed_lo : data_lo;
  const double hi = std::isfinite(fixed_hi) ? fixed_hi : data_hi;
  return NiceRange(lo, hi);
}

}  // namespace

std::vector<double> AxisRange::Ticks() const {
  std::vector<double> ticks;
  if (!(step > 0)) return ticks;
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0; i < 1000; ++i) {
    const double t = first + i * step;
    if (t > hi + 1e-9 * step) break;
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

AxisRange NiceRange(double lo, double hi, int target_ticks) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0, 1, 0.25};
  if (lo > hi) std::swap(lo, hi);
  if (hi == lo) {
    const double pad = lo == 0 ? 1 : std::abs(lo) * 0.1;
    lo -= pad, hi += pad;
  }
  target_ticks = std::max(1, target_ticks);
  const double raw = (hi - lo) / target_ticks;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * power;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * power >= raw * (1 - 1e-9)) {
      step = m * power;
      break;
    }
  AxisRange range;
  range.step = step;
  range.lo = std::floor(lo / step + 1e-9) * step;
  range.hi = std::ceil(hi / step - 1e-9) * step;
  return range;
}

double PlotFrame::X(double value) const {
  return layout.Left() + (value - x.lo) / (x.hi - x.lo) * (layout.Right() - layout.Left());
}

double PlotFrame::Y(double value) const {
  return layout.Bottom() - (value - y.lo) / (y.hi - y.lo) * (layout.Bottom() - layout.Top());
}

PlotFrame LinePlotFrame(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  const double inf = std::numeric_limits<double>::infinity();
  double x_lo = inf, x_hi = -inf, y_lo = inf, y_hi = -inf;
  for (const PlotSeries& s : series) Extent(s.x, &x_lo, &x_hi), Extent(s.y, &y_lo, &y_hi);
  PlotFrame frame;
  frame.layout = options.layout;
  frame.x = AxisFor(x_lo, x_hi, options.x_lo, options.x_hi);
  frame.y = AxisFor(y_lo, y_hi, options.y_lo, options.y_hi);
  return frame;
}

std::string LinePlotSvg(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  const PlotFrame frame = LinePlotFrame(series, options);
  std::ostringstream out;
  out << Axes(frame, options);
  const PlotLayout& l = frame.layout;
  out << "<defs><clipPath id=\"data\"><rect x=\"" << l.Left() << "\" y=\"" << l.Top()
      << "\" width=\"" << l.Right() - l.Left() << "\" height=\"" << l.Bottom() - l.Top()
      << "\"/></clipPath></defs>\n<g clip-path=\"url(#data)\" fill=\"none\">\n";
  for (const PlotSeries& s : series) {
    std::string points;
    auto flush = [&] {
      if (points.empty()) return;
      out << "<polyline stroke=\"" << XmlEscape(s.color) << "\" stroke-width=\""
          << Fixed(s.stroke_width, 2) << "\" stroke-linejoin=\"round\" points=\"" << points
          << "\"/>\n";
      points.clear();
    };
    const size_t n = std::min(s.x.size(), s.y.size());
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        flush();
        continue;
      }
      if (!points.empty()) points += ' ';
      points += Fixed(frame.X(s.x[i]), 2) + "," + Fixed(frame.Y(s.y[i]), 2);
    }
    flush();
  }
  out << "</g>\n";
  int row = 0;
  for (const PlotSeries& s : series) {
    if (s.label.empty()) continue;
    const double y = l.Top() + 8 + 16 * row++;
    out << "<line x1=\"" << l.Right() + 8 << "\" y1=\"" << y << "\" x2=\"" << l.Right() + 26
        << "\" y2=\"" << y << "\" stroke=\"" << XmlEscape(s.color) << "\" stroke-width=\""
        << Fixed(std::max(2.0, s.stroke_width), 2) << "\"/>\n"
        << Text(l.Right() + 30, y + 4, s.label, "start", 11);
  }
  out << "</svg>\n";
  return out.str();
}

Histogram MakeHistogram(const std::vector<double>& values, int bins, double lo, double hi) {
  Histogram h;
  bins = std::max(1, bins);
  if (!(hi > lo)) hi = lo + 1;
  for (int b = 0; b <= bins; ++b) h.edges.push_back(lo + (hi - lo) * b / bins);
  h.counts.assign(bins, 0);
  for (double v : values) {
    if (std::isnan(v)) continue;
    if (v < lo || v > hi) {
      ++h.outside;
      continue;
    }
    const int b = std::min(bins - 1, static_cast<int>((v - lo) / (hi - lo) * bins));
    ++h.counts[b];
  }
  return h;
}

std::string HistogramSvg(const Histogram& histogram, const PlotOptions& options, double marker,
                         const std::string& marker_label) {
  PlotFrame frame;
  frame.layout = options.layout;
  long long most = 0;
  for (long long c : histogram.counts) most = std::max(most, c);
  const double x_lo = histogram.edges.empty() ? 0 : histogram.edges.front();
  const double x_hi = histogram.edges.empty() ? 1 : histogram.edges.back();
  frame.x = AxisFor(x_lo, x_hi, options.x_lo, options.x_hi);
  frame.y = AxisFor(0, static_cast<double>(std::max<long long>(most, 1)), options.y_lo,
                    options.y_hi);
  std::ostringstream out;
  out << Axes(frame, options) << "<g fill=\"#4c78a8\" stroke=\"white\" stroke-width=\"0.5\">\n";
  for (size_t b = 0; b < histogram.counts.size(); ++b) {
    const double x0 = frame.X(histogram.edges[b]), x1 = frame.X(histogram.edges[b + 1]);
    const double top = frame.Y(static_cast<double>(histogram.counts[b]));
    out << "<rect x=\"" << Fixed(x0, 2) << "\" y=\"" << Fixed(top, 2) << "\" width=\""
        << Fixed(x1 - x0, 2) << "\" height=\"" << Fixed(frame.Y(0) - top, 2) << "\"/>\n";
  }
  out << "</g>\n";
  if (std::isfinite(marker)) {
    const double x = frame.X(marker);
    const PlotLayout& l = frame.layout;
    out << "<line x1=\"" << Fixed(x, 2) << "\" y1=\"" << l.Top() << "\" x2=\"" << Fixed(x, 2)
        << "\" y2=\"" << l.Bottom() << "\" stroke=\"#d62728\" stroke-width=\"1.5\" "
        << "stroke-dasharray=\"5,3\"/>\n"
        << Text(x + 4, l.Top() + 14, marker_label, "start", 11, " fill=\"#d62728\"");
  }
  out << "</svg>\n";
  return out.str();
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace meshcap
