#include "report/svg_plot.h"

#include <gtest/gtest.h>

#include <regex>

#include "report/report.h"

namespace meshcap {
namespace {

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(NiceRange, RoundsOutToStepsOfOneTwoOrFive) {
  const AxisRange a = NiceRange(0, 2);
  EXPECT_DOUBLE_EQ(a.lo, 0);
  EXPECT_DOUBLE_EQ(a.hi, 2);
  EXPECT_DOUBLE_EQ(a.step, 0.5);
  const AxisRange b = NiceRange(0.93, 0.999);
  EXPECT_NEAR(b.step, 0.02, 1e-12);
  EXPECT_NEAR(b.lo, 0.92, 1e-12);
  EXPECT_NEAR(b.hi, 1.0, 1e-12);
  EXPECT_EQ(b.Ticks().size(), 5u);
  const AxisRange c = NiceRange(3, 3);  // a constant series still gets an axis
  EXPECT_LT(c.lo, 3);
  EXPECT_GT(c.hi, 3);
  const AxisRange d = NiceRange(NAN, 1);
  EXPECT_DOUBLE_EQ(d.lo, 0);
  EXPECT_DOUBLE_EQ(d.hi, 1);
}

TEST(LinePlotSvg, KnownSeriesGivesItsPixelCoordinates) {
  PlotSeries s;
  s.x = {0, 1, 2};
  s.y = {0, 0.5, 1};
  PlotOptions options;
  options.y_lo = 0, options.y_hi = 1;
  // Default layout: data area x 64 .. 530, y 30 .. 254 (SVG y down); x axis 0 .. 2.
  const PlotFrame frame = LinePlotFrame({s}, options);
  EXPECT_DOUBLE_EQ(frame.x.lo, 0);
  EXPECT_DOUBLE_EQ(frame.x.hi, 2);
  EXPECT_DOUBLE_EQ(frame.X(1), 297);
  EXPECT_DOUBLE_EQ(frame.Y(0.5), 142);
  const std::string svg = LinePlotSvg({s}, options);
  EXPECT_NE(svg.find("points=\"64.00,254.00 297.00,142.00 530.00,30.00\""), std::string::npos)
      << svg;
  EXPECT_NE(svg.find("width=\"640\" height=\"300\""), std::string::npos);
  // y ticks every 0.2 inside the fixed limits, labelled with the one decimal they need.
  EXPECT_DOUBLE_EQ(frame.y.step, 0.2);
  for (const char* label : {">0.0<", ">0.2<", ">0.4<", ">0.6<", ">0.8<", ">1.0<"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  EXPECT_EQ(svg.find(">1.2<"), std::string::npos);
  EXPECT_EQ(svg.find(">0.20<"), std::string::npos);
}

TEST(LinePlotSvg, UnknownValuesBreakTheLine) {
  PlotSeries s;
  s.label = "cam<0>";
  s.x = {10, 11, 12, 13, 14};
  s.y = {1, 2, NAN, 3, 4};
  const std::string svg = LinePlotSvg({s}, {});
  EXPECT_EQ(Count(svg, "<polyline"), 2);
  // The data range 1 .. 4 gets axis 1 .. 4 and x 10 .. 14, both with steps of 1.
  const PlotFrame frame = LinePlotFrame({s}, {});
  EXPECT_DOUBLE_EQ(frame.y.lo, 1);
  EXPECT_DOUBLE_EQ(frame.y.hi, 4);
  EXPECT_DOUBLE_EQ(frame.x.lo, 10);
  EXPECT_DOUBLE_EQ(frame.x.hi, 14);
  EXPECT_NE(svg.find("cam&lt;0&gt;"), std::string::npos);  // the legend is escaped
}

TEST(MakeHistogram, CountsEqualWidthBinsWithTheTopEdgeInTheLastBin) {
  const Histogram h = MakeHistogram({0, 0.1, 0.5, 0.99, 1.0, 1.5, -0.1, NAN}, 4, 0, 1);
  ASSERT_EQ(h.edges.size(), 5u);
  EXPECT_DOUBLE_EQ(h.edges[1], 0.25);
  EXPECT_EQ(h.counts, (std::vector<long long>{2, 0, 1, 2}));
  EXPECT_EQ(h.outside, 2);
}

TEST(HistogramSvg, TallestBarFillsTheAxis) {
  const Histogram h = MakeHistogram({0, 0.1, 0.5, 0.99, 1.0}, 4, 0, 1);
  const std::string svg = HistogramSvg(h, {}, 0.5, "mean");
  // Counts 2, 0, 1, 2 on a 0 .. 2 axis: bar 0 spans the data area's full height 30 .. 254,
  // bar 2 half of it; x 0 .. 1 maps to 64 .. 530, so a bin is 116.5 px wide.
  EXPECT_NE(svg.find("<rect x=\"64.00\" y=\"30.00\" width=\"116.50\" height=\"224.00\"/>"),
            std::string::npos)
      << svg;
  EXPECT_NE(svg.find("<rect x=\"297.00\" y=\"142.00\" width=\"116.50\" height=\"112.00\"/>"),
            std::string::npos);
  EXPECT_NE(svg.find("x1=\"297.00\""), std::string::npos);  // the marker at 0.5
  EXPECT_EQ(Count(svg, "<rect x=\""), 4 + 1);  // four bars and the frame
}

TEST(HistogramSvg, LogAxisIsLabelledWithPowersOfTen) {
  // Confidences 20, 300, 300, 5000 as log10, in decades 1 .. 4.
  const std::vector<double> exponents = {std::log10(20.0), std::log10(300.0), std::log10(300.0),
                                         std::log10(5000.0)};
  const Histogram h = MakeHistogram(exponents, 3, 1, 4);
  EXPECT_EQ(h.counts, (std::vector<long long>{1, 2, 1}));
  PlotOptions options;
  options.x_log10 = true;
  options.x_lo = 1, options.x_hi = 4;
  const std::string svg = HistogramSvg(h, options);
  for (const char* label : {">10<", ">100<", ">1000<", ">10000<"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  // The exponents themselves are not shown (the y axis has decimals: 0.0 .. 2.0).
  EXPECT_EQ(svg.find(">3<"), std::string::npos);
  EXPECT_EQ(svg.find(">4<"), std::string::npos);
}

TEST(XmlEscape, EscapesMarkup) {
  EXPECT_EQ(XmlEscape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
}

TEST(Base64, MatchesRfc4648Vectors) {
  EXPECT_EQ(Base64(""), "");
  EXPECT_EQ(Base64("f"), "Zg==");
  EXPECT_EQ(Base64("fo"), "Zm8=");
  EXPECT_EQ(Base64("foo"), "Zm9v");
  EXPECT_EQ(Base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64(std::string("\xff\x00\x10", 3)), "/wAQ");
}

TEST(ShownRows, SpreadsFromFirstToLast) {
  EXPECT_EQ(ShownRows(24, 3), (std::vector<int>{0, 12, 23}));
  EXPECT_EQ(ShownRows(2, 3), (std::vector<int>{0, 1}));
  EXPECT_EQ(ShownRows(5, 1), (std::vector<int>{0}));
  EXPECT_TRUE(ShownRows(0, 3).empty());
}

}  // namespace
}  // namespace meshcap
