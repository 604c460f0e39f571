// The report of the bundled sample (blend_samples/cesium_walk), as `meshcap run` wrote it into
// build/report/cesium_walk (the ctest fixture report.sample_run, see tests/CMakeLists.txt).
#include "report/report.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "io/npy.h"
#include "io/pc2.h"
#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

fs::path BuildDir() { return MESHCAP_BUILD_DIR; }

fs::path SampleOut() { return BuildDir() / "report" / "cesium_walk"; }

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

std::string SummaryTableOf(const std::string& html) {
  const size_t begin = html.find("<table class=\"summary\">");
  const size_t end = html.find("</table>", begin);
  if (begin == std::string::npos || end == std::string::npos) return "";
  return html.substr(begin, end - begin);
}

class SampleReport : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(SampleOut() / "report.html"))
      GTEST_FAIL() << SampleOut() << ": no report.html; the fixture report.sample_run writes it";
  }
};

TEST_F(SampleReport, SummaryMatchesMetricsJsonAndTheGroundTruth) {
  const ReportData data = LoadReportData(SampleOut());
  const ReportSummary s = SummarizeReport(data);
  std::ifstream in(SampleOut() / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(in);
  EXPECT_EQ(s.features, metrics["features"].get<int>());
  EXPECT_EQ(s.selected, metrics["selected"].get<int>());
  EXPECT_EQ(s.frames, 24);
  EXPECT_DOUBLE_EQ(s.mean_confidence, metrics["mean_confidence"].get<double>());
  const nlohmann::json& summary = metrics["summary"];
  EXPECT_NEAR(s.overlap, summary["overlap"].get<double>(), 1e-12);
  EXPECT_NEAR(s.volume_change, summary["volume_change"].get<double>(), 1e-12);
  EXPECT_NEAR(s.triangle_quality, summary["triangle_quality"].get<double>(), 1e-12);
  EXPECT_NEAR(s.triangle_quality_change, summary["triangle_quality_change"].get<double>(), 1e-12);
  // The counts are the run's tracks.npz: its trajectories and those marked selected.
  const auto tracks = ReadNpz(SampleOut() / "tracks.npz");
  EXPECT_EQ(s.features,
            static_cast<int>(NpzMember(tracks, "positions", SampleOut() / "tracks.npz").shape[1]));
  const NpyArray& selected = NpzMember(tracks, "selected", SampleOut() / "tracks.npz");
  EXPECT_EQ(s.selected, static_cast<int>(std::count(selected.bytes.begin(),
                                                     selected.bytes.end(), uint8_t{1})));
  // The default run on the sample, loosely (issue 6's end-to-end bounds): measured in session
  // 13 overlap 0.938, volume change 0.0 %, mean vertex error 13.5 mm, p95 32.7 mm (below).
  EXPECT_GT(s.overlap, 0.92);
  EXPECT_LT(std::abs(s.volume_change), 0.02);

  // The sample has ground truth: the pooled vertex error, recomputed here from the files.
  ASSERT_TRUE(s.error_mean && s.error_p95) << data.ground_truth_note;
  const NpyArray truth_npy =
      ReadNpy(testing::SampleCapture() / "ground_truth" / "vertices.npy");
  const std::vector<float> truth = truth_npy.ToFloat();
  const size_t V = truth_npy.shape[1];
  const Pc2 pc2 = ReadPc2(SampleOut() / "anim.pc2");
  ASSERT_EQ(pc2.samples.size(), data.frames.size());
  std::vector<double> errors;
  double sum = 0;
  for (size_t row = 0; row < data.frames.size(); ++row)
    for (size_t v = 0; v < V; ++v) {
      const float* t = truth.data() + (static_cast<size_t>(data.frames[row]) * V + v) * 3;
      const double e = (pc2.samples[row].row(v).cast<double>() -
                        Eigen::RowVector3d(t[0], t[1], t[2])).norm();
      errors.push_back(e), sum += e;
    }
  EXPECT_NEAR(*s.error_mean, sum / errors.size(), 1e-9);
  EXPECT_NEAR(*s.error_p95, Percentile(errors, 95), 1e-9);
  EXPECT_GT(*s.error_p95, *s.error_mean);
  EXPECT_LT(*s.error_mean, 0.02);   // issue 6's 2 cm (measured 13.5 mm)
  EXPECT_LT(*s.error_p95, 0.045);   // measured 32.7 mm
}

TEST_F(SampleReport, PageShowsTheSummaryRowPlotsAndPictures) {
  const std::string html = ReadText(SampleOut() / "report.html");
  const ReportSummary s = SummarizeReport(LoadReportData(SampleOut()));
  char cell[64];
  std::snprintf(cell, sizeof(cell), "<td>%.1f%%</td>", 100 * s.overlap);
  const std::string table = SummaryTableOf(html);
  EXPECT_NE(table.find(cell), std::string::npos) << cell << "\n" << table;
  EXPECT_NE(table.find("<td>" + std::to_string(s.features) + "</td>"), std::string::npos);
  std::snprintf(cell, sizeof(cell), "<td>%.1f mm</td>", 1000 * *s.error_p95);
  EXPECT_NE(table.find(cell), std::string::npos) << cell;
  // The sample has exact masks: the run's overlap against them, as eval measures it.
  const EvalReport truth = EvaluateRun(SampleOut(), testing::SampleCapture() / "ground_truth",
                                       testing::SampleCapture() / "scan.obj");
  ASSERT_TRUE(truth.truth.measured) << truth.truth.note;
  std::snprintf(cell, sizeof(cell), "Against the exact masks: overlap %.3f", truth.truth.overlap);
  EXPECT_NE(html.find(cell), std::string::npos) << cell;
  // Three plots (overlap, error, confidence) and, for 3 frames x 2 cameras, input + outline +
  // tracks.
  EXPECT_EQ(Count(html, "<img src=\"data:image/svg+xml;base64,"), 3);
  EXPECT_EQ(Count(html, "<img src=\"data:image/jpeg;base64,"), 18);
  // One overlap line per camera and the mean: the plot is the first image.
  const size_t start = html.find("data:image/svg+xml;base64,") + 26;
  const std::string b64 = html.substr(start, html.find('"', start) - start);
  std::string svg;  // base64-decoded
  {
    static const std::string alphabet =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    uint32_t buffer = 0;
    int bits = 0;
    for (char c : b64) {
      if (c == '=') break;
      buffer = (buffer << 6) | static_cast<uint32_t>(alphabet.find(c));
      bits += 6;
      if (bits >= 8) bits -= 8, svg += static_cast<char>((buffer >> bits) & 0xff);
    }
  }
  EXPECT_EQ(Count(svg, "<polyline"), 8 + 1);
  for (int c = 0; c < 8; ++c)
    EXPECT_NE(svg.find(">cam0" + std::to_string(c) + "<"), std::string::npos) << c;
}

TEST_F(SampleReport, ReportCommandRegeneratesTheSamePage) {
  const std::string cli = MESHCAP_CLI;
  const fs::path html = BuildDir() / "report" / "regenerated.html";
  fs::remove(html);
  const std::string command = cli + " report " + SampleOut().string() + " -o " +
                              html.string() + " > " + (BuildDir() / "report" / "report_cli.log").string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::string again = ReadText(html), first = ReadText(SampleOut() / "report.html");
  EXPECT_FALSE(SummaryTableOf(again).empty());
  EXPECT_EQ(SummaryTableOf(again), SummaryTableOf(first));
  EXPECT_EQ(Count(again, "<img "), Count(first, "<img "));
}

// Pages of runs over several T_DIST values must tell which is which: the page lists run.json's
// options, the paper's thresholds first, and names T_DIST and the flow in its heading.
TEST_F(SampleReport, PageListsTheOptionsTheRunUsed) {
  const nlohmann::json options =
      nlohmann::json::parse(ReadText(SampleOut() / "run.json")).at("options");
  const std::string t_dist = options.at("t-dist").dump();
  const std::string flow = options.at("flow").get<std::string>();
  const ReportData data = LoadReportData(SampleOut());
  ASSERT_EQ(data.settings.size(), options.size());
  EXPECT_EQ(data.settings[0].first, "t-match");
  EXPECT_EQ(data.settings[3], std::make_pair(std::string("t-dist"), t_dist));
  const std::string html = ReadText(SampleOut() / "report.html");
  const size_t begin = html.find("<h2>Settings</h2>");
  ASSERT_NE(begin, std::string::npos);
  const std::string section = html.substr(begin, html.find("<h2>", begin + 1) - begin);
  EXPECT_NE(section.find("<tr><td>t-dist (T_DIST)</td><td>" + t_dist + "</td></tr>"),
            std::string::npos) << section;
  EXPECT_LT(section.find("t-dist (T_DIST)"), section.find("<details>"));
  EXPECT_NE(section.find("<tr><td>flow-set</td><td>alpha="), std::string::npos);
  EXPECT_NE(html.find("<h1>MeshCap report: cesium_walk (T_DIST " + t_dist + ", flow " + flow +
                      ")</h1>"),
            std::string::npos);
}

TEST(LoadReportData, NamesTheMissingFile) {
  const fs::path empty = testing::ScratchDir("report_empty");
  std::string message = testing::InvalidArgumentMessage([&] { LoadReportData(empty); });
  EXPECT_EQ(message, empty.string() + ": not the output folder of `meshcap run` (it has no "
                     "run.json, anim.pc2 or tracks.npz)");
  testing::WriteText(empty / "anim.pc2", "");
  message = testing::InvalidArgumentMessage([&] { LoadReportData(empty); });
  EXPECT_NE(message.find((empty / "run.json").string() + ": missing"), std::string::npos)
      << message;
}

TEST_F(SampleReport, GroundTruthAskedForButMissingIsAnError) {
  const fs::path nowhere = testing::ScratchDir("report_no_truth");
  const std::string message =
      testing::InvalidArgumentMessage([&] { LoadReportData(SampleOut(), nowhere); });
  EXPECT_NE(message.find("vertices.npy"), std::string::npos) << message;
}

// Done-when of issue 9: the page opens in headless Chromium, every image decodes with a size,
// and the screenshot (kept as build/report/report_screenshot.png) shows the plots.
TEST_F(SampleReport, RendersInHeadlessChromiumWithEveryImageLoaded) {
  const std::string chromium = MESHCAP_CHROMIUM;
  if (chromium.empty() || chromium.find("NOTFOUND") != std::string::npos)
    GTEST_SKIP() << "chromium not installed (scripts/setup.sh installs it)";
  const fs::path dir = BuildDir() / "report";
  const fs::path profile = testing::ScratchDir("report_chromium_profile");
  const fs::path screenshot = dir / "report_screenshot.png", dom = dir / "report_dom.html";
  fs::remove(screenshot), fs::remove(dom);
  const std::string base =
      chromium +
      " --headless --no-sandbox --disable-gpu --disable-background-networking"
      " --disable-component-update --disable-sync --no-first-run --hide-scrollbars"
      " --virtual-time-budget=5000 --user-data-dir=" + profile.string();
  const std::string url = "file://" + fs::absolute(SampleOut() / "report.html").string();
  const std::string log = " 2>>" + (dir / "chromium.log").string();
  ASSERT_EQ(std::system((base + " --dump-dom " + url + " > " + dom.string() + log).c_str()), 0);
  ASSERT_EQ(std::system((base + " --window-size=1280,4000 --screenshot=" + screenshot.string() +
                         " " + url + log).c_str()), 0);

  const std::string page = ReadText(dom);
  std::smatch match;
  ASSERT_TRUE(std::regex_search(page, match, std::regex("data-images=\"([^\"]*)\"")))
      << "the page's load handler did not run";
  std::vector<std::pair<int, int>> sizes;
  const std::string list = match[1];
  const std::regex size("(\\d+)x(\\d+)");
  for (auto it = std::sregex_iterator(list.begin(), list.end(), size); it != std::sregex_iterator();
       ++it)
    sizes.emplace_back(std::stoi((*it)[1]), std::stoi((*it)[2]));
  ASSERT_EQ(sizes.size(), 21u) << list;
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(sizes[i], std::make_pair(720, 300)) << i;  // plots
  for (size_t i = 3; i < sizes.size(); ++i) EXPECT_EQ(sizes[i], std::make_pair(320, 320)) << i;

  const cv::Mat shot = cv::imread(screenshot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(shot.empty()) << screenshot;
  EXPECT_EQ(shot.cols, 1280);
  EXPECT_EQ(shot.rows, 4000);
  cv::Scalar mean, stddev;
  cv::meanStdDev(shot, mean, stddev);
  EXPECT_GT(stddev[0], 20) << "blank screenshot";
  // The plots are on screen: the overlap plot's first camera line (#1f77b4), the histogram's
  // bars (#4c78a8) and the pictures' red model outline.
  auto pixels_near = [&](int b, int g, int r) {
    cv::Mat near;
    cv::inRange(shot, cv::Scalar(b - 12, g - 12, r - 12), cv::Scalar(b + 12, g + 12, r + 12), near);
    return cv::countNonZero(near);
  };
  EXPECT_GT(pixels_near(180, 119, 31), 300);
  EXPECT_GT(pixels_near(168, 120, 76), 2000);
  // The reprojected model is tinted and outlined in red: clearly red pixels (red above both
  // other channels by 60) exist only there; the sample's subject is white, blue and green.
  std::vector<cv::Mat> bgr;
  cv::split(shot, bgr);
  cv::Mat red_over = bgr[2] - cv::max(bgr[0], bgr[1]);  // saturates at 0
  const int reddish = cv::countNonZero(red_over > 60);
  std::cout << "screenshot: " << pixels_near(180, 119, 31) << " overlap-line pixels, "
            << pixels_near(168, 120, 76) << " histogram pixels, " << reddish << " red pixels\n";
  EXPECT_GT(reddish, 5000);
}

}  // namespace
}  // namespace meshcap
