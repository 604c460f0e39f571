#include "report/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "camera/rasterize.h"
#include "eval/run_folder.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "io/npy.h"
#include "mesh/mesh_io.h"
#include "pipeline/run_options.h"
#include "report/svg_plot.h"
#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

namespace fs = std::filesystem;

bool ReportOptions::Check(std::string* error) const {
  if (shown_frames < 0) return *error = "shown_frames must be >= 0", false;
  if (shown_cameras < 0) return *error = "shown_cameras must be >= 0", false;
  if (picture_size < 16) return *error = "picture_size must be >= 16 px", false;
  if (trail < 0) return *error = "trail must be >= 0", false;
  if (histogram_bins < 1) return *error = "histogram_bins must be >= 1", false;
  return true;
}

namespace {

nlohmann::json ReadJson(const fs::path& path) { return ReadRunJsonFile(path); }

template <typename T>
T Field(const nlohmann::json& json, const char* name, const fs::path& file) {
  if (!json.contains(name)) ThrowInvalid(file.string(), ": no '", name, "'");
  try {
    return json[name].get<T>();
  } catch (const nlohmann::json::exception&) {
    ThrowInvalid(file.string(), ": '", name, "' has the wrong type");
  }
}

RunMetrics ParseMetrics(const nlohmann::json& json, const fs::path& file) {
  RunMetrics m;
  for (const nlohmann::json& f : Field<nlohmann::json>(json, "frames", file)) {
    FrameMetrics frame;
    frame.frame = Field<int>(f, "frame", file);
    frame.overlap = Field<double>(f, "overlap", file);
    frame.overlap_per_camera = Field<std::vector<double>>(f, "overlap_per_camera", file);
    frame.volume_change = Field<double>(f, "volume_change", file);
    frame.triangle_quality = Field<double>(f, "triangle_quality", file);
    frame.triangle_quality_change = f.value("triangle_quality_change", 0.0);
    m.frames.push_back(std::move(frame));
  }
  m.features = Field<int>(json, "features", file);
  m.selected = json.value("selected", 0);
  m.mean_confidence = Field<double>(json, "mean_confidence", file);
  m.timing = json.value("timing", std::map<std::string, double>{});
  m.scan_volume = json.value("scan_volume", 0.0);
  m.scan_triangle_quality = json.value("scan_triangle_quality", 0.0);
  return m;
}

// One recorded option as short text: numbers as run.json writes them, strings bare, the
// nested ones (flow-set) inline so a row stays one line wide.
std::string OptionText(const nlohmann::json& value) {
  if (value.is_string()) {
    const std::string& text = value.get_ref<const std::string&>();
    return text.empty() ? "\"\"" : text;
  }
  if (value.is_object() || value.is_array()) {
    std::string text;
    for (const auto& [key, item] : value.items())
      text += (text.empty() ? "" : ", ") + (value.is_object() ? key + "=" : "") + OptionText(item);
    return value.is_object() ? text : "[" + text + "]";
  }
  return value.dump();
}

// The paper's thresholds, shown first and outside the collapsed rest, as
// T_DIST is what runs are usually compared over.
const char* const kPaperThresholds[][2] = {
    {"t-match", "T_MATCH"}, {"t-conf", "T_CONF"}, {"t-sil", "T_SIL"}, {"t-dist", "T_DIST"}};

const char* PaperName(const std::string& option) {
  for (const auto& [flag, paper] : kPaperThresholds)
    if (option == flag) return paper;
  return nullptr;
}

// run.json's "options", the paper's thresholds first, then the rest by name. A run.json from
// before options were recorded has none, and the page just leaves the section out.
std::vector<std::pair<std::string, std::string>> ParseSettings(const nlohmann::json& run) {
  std::vector<std::pair<std::string, std::string>> settings;
  const auto options = run.find("options");
  if (options == run.end() || !options->is_object()) return settings;
  for (const auto& [flag, paper] : kPaperThresholds)
    if (options->contains(flag)) settings.emplace_back(flag, OptionText((*options)[flag]));
  for (const auto& [name, value] : options->items())
    if (!PaperName(name)) settings.emplace_back(name, OptionText(value));
  return settings;
}

// The value this build runs a setting with when no flag is given (run.json's text), or null for
// a setting it does not know (a run.json from another version).
const std::string* DefaultSetting(const std::string& name) {
  static const std::map<std::string, std::string> defaults = [] {
    std::map<std::string, std::string> out;
    const nlohmann::json options = RunOptionsJson(PipelineOptions());  // items() only refers to it
    for (const auto& [flag, value] : options.items()) out[flag] = OptionText(value);
    return out;
  }();
  const auto found = defaults.find(name);
  return found == defaults.end() ? nullptr : &found->second;
}

const std::string* Setting(const ReportData& data, const std::string& name) {
  for (const auto& [option, value] : data.settings)
    if (option == name) return &value;
  return nullptr;
}

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

std::string Escape(const std::string& text) { return XmlEscape(text); }

const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};

std::string SvgImage(const std::string& svg, const std::string& alt, int width, int height) {
  return "<img src=\"data:image/svg+xml;base64," + Base64(svg) + "\" width=\"" +
         std::to_string(width) + "\" height=\"" + std::to_string(height) + "\" alt=\"" +
         Escape(alt) + "\">";
}

std::string JpegImage(const cv::Mat& image, const std::string& alt) {
  std::vector<uchar> bytes;
  cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, 88});
  return "<img src=\"data:image/jpeg;base64," +
         Base64(std::string(bytes.begin(), bytes.end())) + "\" width=\"" +
         std::to_string(image.cols) + "\" height=\"" + std::to_string(image.rows) +
         "\" alt=\"" + Escape(alt) + "\">";
}

// A distinct, bright colour per track (golden-ratio hues), BGR.
cv::Scalar TrackColor(int n) {
  const double hue = std::fmod(n * 0.6180339887, 1.0) * 180.0;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 210, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

std::string SummaryTable(const ReportSummary& s, const std::string& name) {
  std::ostringstream out;
  out << "<table class=\"summary\"><tr><th>SEQ</th><th>frames</th><th>FEAT</th>"
      << "<th>constraints</th><th>CV [m<sup>-1</sup>]</th><th>OVLP</th><th>VOL</th>"
      << "<th>QLT</th><th>QLT change</th>";
  if (s.error_mean) out << "<th>vertex error mean</th><th>vertex error p95</th>";
  out << "</tr>\n<tr><td>" << Escape(name) << "</td><td>" << s.frames << "</td><td>"
      << s.features << "</td><td>" << s.selected << "</td><td>" << Fixed(s.mean_confidence, 2)
      << "</td><td>" << Fixed(100 * s.overlap, 1) << "%</td><td>"
      << Fixed(100 * s.volume_change, 1) << "%</td><td>" << Fixed(s.triangle_quality, 3)
      << "</td><td>" << Fixed(s.triangle_quality_change, 3) << "</td>";
  if (s.error_mean)
    out << "<td>" << Fixed(1000 * *s.error_mean, 1) << " mm</td><td>"
        << Fixed(1000 * *s.error_p95, 1) << " mm</td>";
  out << "</tr></table>\n";
  return out.str();
}

std::string SettingsSection(const ReportData& data) {
  if (data.settings.empty()) return "";
  auto changed = [](const std::string& name, const std::string& value) {
    const std::string* fallback = DefaultSetting(name);
    return fallback && *fallback != value ? fallback : nullptr;
  };
  auto row = [&](const std::string& name, const std::string& value) {
    const char* paper = PaperName(name);
    const std::string* fallback = changed(name, value);
    return "<tr><td>" + Escape(name) + (paper ? Concat(" (", paper, ")") : "") + "</td><td>" +
           Escape(value) + (fallback ? " <em>(default " + Escape(*fallback) + ")</em>" : "") +
           "</td></tr>\n";
  };
  // The paper's thresholds and every setting changed from its default in view; the rest folded.
  std::string shown, rest;
  size_t rest_count = 0;
  for (const auto& [name, value] : data.settings) {
    if (PaperName(name) || changed(name, value)) {
      shown += row(name, value);
    } else {
      rest += row(name, value);
      ++rest_count;
    }
  }
  std::string html = "<h2>Settings</h2>\n";
  const std::string head = "<table class=\"settings\"><tr><th>option</th><th>value</th></tr>\n";
  if (!shown.empty()) html += head + shown + "</table>\n";
  if (rest_count)
    html += "<details><summary>" + std::to_string(rest_count) +
            " other settings, at their defaults</summary>\n" + head + rest + "</table></details>\n";
  return html + "<p class=\"note\">As run.json records them, by the flag names of "
                "<code>meshcap run</code>; a default is this build's.</p>\n";
}

// Fig. 6: overlap per frame, one line per camera and their mean.
std::string OverlapPlot(const ReportData& data, const std::vector<std::string>& cameras) {
  const RunMetrics& m = data.metrics;
  std::vector<PlotSeries> series;
  size_t camera_count = 0;
  for (const FrameMetrics& f : m.frames)
    camera_count = std::max(camera_count, f.overlap_per_camera.size());
  for (size_t c = 0; c < camera_count; ++c) {
    PlotSeries s;
    s.label = c < cameras.size() ? cameras[c] : "camera " + std::to_string(c);
    s.color = kPalette[c % std::size(kPalette)];
    s.stroke_width = 1.2;
    for (const FrameMetrics& f : m.frames) {
      s.x.push_back(f.frame);
      s.y.push_back(c < f.overlap_per_camera.size() ? 100 * f.overlap_per_camera[c] : NAN);
    }
    series.push_back(std::move(s));
  }
  PlotSeries mean;
  mean.label = "mean";
  mean.color = "#000000";
  mean.stroke_width = 2.5;
  for (const FrameMetrics& f : m.frames) mean.x.push_back(f.frame), mean.y.push_back(100 * f.overlap);
  series.push_back(std::move(mean));
  PlotOptions options;
  options.title = "Multi-view silhouette overlap per frame";
  options.x_label = "capture frame";
  options.y_label = "overlap [%]";
  options.y_hi = 100;
  options.layout.width = 720;
  return SvgImage(LinePlotSvg(series, options), "overlap per frame and camera",
                  options.layout.width, options.layout.height);
}

std::string ErrorPlot(const EvalReport& eval) {
  PlotSeries mean, p95, max;
  mean.label = "mean", mean.color = "#1f77b4", mean.stroke_width = 2;
  p95.label = "95th pct", p95.color = "#ff7f0e";
  max.label = "max", max.color = "#bbbbbb";
  for (const VertexError& e : eval.frames) {
    mean.x.push_back(e.frame), mean.y.push_back(1000 * e.mean);
    p95.x.push_back(e.frame), p95.y.push_back(1000 * e.p95);
    max.x.push_back(e.frame), max.y.push_back(1000 * e.max);
  }
  PlotOptions options;
  options.title = "Vertex error against ground truth per frame";
  options.x_label = "capture frame";
  options.y_label = "error [mm]";
  options.y_lo = 0;
  options.layout.width = 720;
  return SvgImage(LinePlotSvg({max, p95, mean}, options), "vertex error per frame",
                  options.layout.width, options.layout.height);
}

std::string ConfidencePlot(const ReportData& data, int bins) {
  std::vector<double> exponents;
  for (float c : data.confidence)
    if (c > 0 && std::isfinite(c)) exponents.push_back(std::log10(c));
  if (exponents.empty()) return "<p>No known track positions.</p>";
  // Confidences span decades (rays that nearly intersect give huge values): bins of equal
  // width in log10, over whole decades.
  const auto [lo, hi] = std::minmax_element(exponents.begin(), exponents.end());
  const double first = std::floor(*lo), last = std::max(first + 1, std::ceil(*hi));
  const Histogram histogram = MakeHistogram(exponents, bins, first, last);
  PlotOptions options;
  options.title = "Confidence of the known track positions";
  options.x_label = "confidence [1/m] (1 / distance between the two viewing rays), log scale";
  options.y_label = "positions";
  options.x_log10 = true;
  options.x_lo = first, options.x_hi = last;
  options.layout.width = 720;
  options.layout.margin_right = 40;
  const double mean = data.metrics.mean_confidence;
  std::string html = SvgImage(
      HistogramSvg(histogram, options, mean > 0 ? std::log10(mean) : NAN,
                   "mean " + Fixed(mean, 1)),
      "confidence histogram", options.layout.width, options.layout.height);
  std::vector<double> values(exponents.size());
  for (size_t i = 0; i < values.size(); ++i) values[i] = std::pow(10.0, exponents[i]);
  html += "<p class=\"note\">" + std::to_string(values.size()) + " known positions; median " +
          Fixed(Percentile(values, 50), 1) + " 1/m, 5th percentile " +
          Fixed(Percentile(values, 5), 1) + " 1/m, 95th " + Fixed(Percentile(values, 95), 1) +
          " 1/m.</p>\n";
  return html;
}

// Fig. 4 and 5 for one frame and camera: input | model outline over it | tracks over it.
std::string Pictures(const ReportData& data, const Capture& capture, FrameReader& reader,
                     int row, int camera_index, const ReportOptions& options) {
  const Camera& camera = capture.calibration.cameras[camera_index];
  const int frame = data.frames[row];
  const cv::Mat full = reader.Frame(camera_index, frame);
  const double scale =
      std::min(1.0, static_cast<double>(options.picture_size) / std::max(full.cols, full.rows));
  cv::Mat input;
  cv::resize(full, input, cv::Size(), scale, scale, scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  const cv::Size size = input.size();
  auto to_picture = [&](const Eigen::Vector2d& p) {
    return cv::Point2f(static_cast<float>((p.x() + 0.5) * scale - 0.5),
                       static_cast<float>((p.y() + 0.5) * scale - 0.5));
  };

  // Reprojected model (red) over the input, as Fig. 5.
  const Eigen::MatrixXd V = data.vertices[row].cast<double>();
  cv::Mat model_full = RasterizeSilhouette(camera, V, data.faces), model;
  cv::resize(model_full, model, size, 0, 0, cv::INTER_NEAREST);
  cv::Mat outline = input.clone(), red(size, CV_8UC3, cv::Scalar(40, 40, 230)), tinted;
  cv::addWeighted(input, 0.6, red, 0.4, 0, tinted);
  tinted.copyTo(outline, model);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(model_full, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  for (auto& contour : contours)
    for (cv::Point& p : contour) {
      const cv::Point2f q = to_picture(Eigen::Vector2d(p.x, p.y));
      p = cv::Point(cvRound(q.x), cvRound(q.y));
    }
  cv::drawContours(outline, contours, -1, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);

  // Tracks, as Fig. 4: the selected ones in colour with their recent past, the others small.
  cv::Mat tracks;
  cv::addWeighted(input, 0.7, cv::Mat::zeros(size, CV_8UC3), 0.3, 0, tracks);
  const int N = data.track_count;
  auto pixel_at = [&](int r, int n, cv::Point2f* out) {
    const float* p = data.positions.data() + (static_cast<size_t>(r) * N + n) * 3;
    if (!(data.confidence[static_cast<size_t>(r) * N + n] > 0) || !std::isfinite(p[0]) ||
        !std::isfinite(p[1]) || !std::isfinite(p[2]))
      return false;
    Eigen::Vector2d pixel;
    if (!camera.Project(Eigen::Vector3d(p[0], p[1], p[2]), &pixel) || !camera.InImage(pixel))
      return false;
    *out = to_picture(pixel);
    return true;
  };
  int shown_selected = 0, shown_other = 0;
  cv::Point2f at;
  for (int n = 0; n < N; ++n)
    if (!data.selected[n] && pixel_at(row, n, &at)) {
      cv::circle(tracks, at, 1, cv::Scalar(0, 230, 255), cv::FILLED, cv::LINE_AA);
      ++shown_other;
    }
  for (int n = 0; n < N; ++n) {
    if (!data.selected[n] || !pixel_at(row, n, &at)) continue;
    const cv::Scalar color = TrackColor(n);
    cv::Point2f previous;
    bool has_previous = false;
    for (int r = std::max(0, row - options.trail); r <= row; ++r) {
      cv::Point2f p;
      const bool known = pixel_at(r, n, &p);
      if (known && has_previous) cv::line(tracks, previous, p, color, 1, cv::LINE_AA);
      previous = p, has_previous = known;
    }
    cv::circle(tracks, at, 3, color, cv::FILLED, cv::LINE_AA);
    cv::circle(tracks, at, 3, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    ++shown_selected;
  }

  const std::string where = camera.name + ", frame " + std::to_string(frame);
  std::ostringstream out;
  out << "<div class=\"pictures\">\n<figure>" << JpegImage(input, "input " + where)
      << "<figcaption>input: " << Escape(where) << "</figcaption></figure>\n<figure>"
      << JpegImage(outline, "model over input " + where)
      << "<figcaption>reprojected model (red) over the input</figcaption></figure>\n<figure>"
      << JpegImage(tracks, "tracks " + where) << "<figcaption>" << shown_selected
      << " constraint tracks (last " << options.trail << " frames), " << shown_other
      << " other tracks (yellow)</figcaption></figure>\n</div>\n";
  return out.str();
}

const char* const kStyle = R"(<style>
body { font-family: sans-serif; margin: 24px auto; max-width: 1180px; color: #222; }
h1 { font-size: 22px; } h2 { font-size: 18px; margin-top: 28px; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 8px 0; }
th, td { border: 1px solid #bbb; padding: 4px 10px; text-align: right; font-size: 14px; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
.note { color: #666; font-size: 13px; }
.pictures { display: flex; gap: 10px; flex-wrap: wrap; margin-bottom: 10px; }
figure { margin: 0; } figcaption { font-size: 12px; color: #444; max-width: 320px; }
img { display: block; }
table.settings th, table.settings td { text-align: left; }
table.settings td { max-width: 900px; overflow-wrap: anywhere; }
summary { cursor: pointer; font-size: 14px; margin: 6px 0; }
</style>
)";

}  // namespace

std::string Base64(const std::string& bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8) | uint8_t(bytes[i + 2]);
    out += kAlphabet[v >> 18], out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63], out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = uint8_t(bytes[i]) << 16;
    out += kAlphabet[v >> 18], out += kAlphabet[(v >> 12) & 63], out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8);
    out += kAlphabet[v >> 18], out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::vector<int> ShownRows(int frames, int count) {
  std::vector<int> rows;
  if (frames <= 0 || count <= 0) return rows;
  if (count == 1) return {0};
  for (int i = 0; i < count; ++i) {
    const int row = static_cast<int>(std::lround(static_cast<double>(i) * (frames - 1) / (count - 1)));
    if (rows.empty() || rows.back() != row) rows.push_back(row);
  }
  return rows;
}

ReportData LoadReportData(const fs::path& out_dir, const fs::path& ground_truth) {
  CheckRunFolder(out_dir);
  ReportData data;
  data.out_dir = out_dir;
  const fs::path run_file = out_dir / "run.json";
  const nlohmann::json run = ReadJson(run_file);
  data.capture_dir = Field<std::string>(run, "capture", run_file);
  data.scan = Field<std::string>(run, "scan", run_file);
  data.warnings = run.value("warnings", std::vector<std::string>{});
  data.settings = ParseSettings(run);

  const fs::path metrics_file = out_dir / "metrics.json";
  data.metrics = ParseMetrics(ReadJson(metrics_file), metrics_file);

  const fs::path tracks_file = out_dir / "tracks.npz";
  if (!fs::exists(tracks_file)) ThrowInvalid(tracks_file.string(), ": missing");
  const auto arrays = ReadNpz(tracks_file);
  const NpyArray& frames = NpzMember(arrays, "frames", tracks_file);
  const NpyArray& positions = NpzMember(arrays, "positions", tracks_file);
  const NpyArray& confidence = NpzMember(arrays, "confidence", tracks_file);
  const NpyArray& selected = NpzMember(arrays, "selected", tracks_file);
  if (frames.dtype != "<i4" || frames.shape.size() != 1)
    ThrowInvalid(tracks_file.string(), ": 'frames' must be int32 [F]");
  const size_t F = frames.shape[0];
  if (positions.shape.size() != 3 || positions.shape[0] != F || positions.shape[2] != 3)
    ThrowInvalid(tracks_file.string(), ": 'positions' must be [", F, ", N, 3]");
  const size_t N = positions.shape[1];
  if (confidence.shape != std::vector<size_t>{F, N})
    ThrowInvalid(tracks_file.string(), ": 'confidence' must be [", F, ", ", N, "]");
  if (selected.shape != std::vector<size_t>{N} || selected.dtype != "|b1")
    ThrowInvalid(tracks_file.string(), ": 'selected' must be bool [", N, "]");
  data.frames.resize(F);
  std::memcpy(data.frames.data(), frames.bytes.data(), F * 4);
  data.track_count = static_cast<int>(N);
  data.positions = positions.ToFloat();
  data.confidence = confidence.ToFloat();
  data.selected.resize(N);
  for (size_t n = 0; n < N; ++n) data.selected[n] = selected.bytes[n] != 0;
  if (data.metrics.frames.size() != F && !data.metrics.frames.empty())
    ThrowInvalid(metrics_file.string(), ": ", data.metrics.frames.size(), " frames, but ",
                 tracks_file.string(), " has ", F);

  const fs::path pc2_file = out_dir / "anim.pc2";
  Pc2 pc2 = ReadPc2(pc2_file);
  if (pc2.samples.size() != F)
    ThrowInvalid(pc2_file.string(), ": ", pc2.samples.size(), " samples for ", F, " frames in ",
                 tracks_file.string());
  data.vertices = std::move(pc2.samples);
  const TriangleMesh scan = ReadTriangleMesh(data.scan);
  if (!data.vertices.empty() && data.vertices.front().rows() != scan.V.rows())
    ThrowInvalid(pc2_file.string(), ": ", data.vertices.front().rows(), " vertices, but the scan ",
                 data.scan.string(), " has ", scan.V.rows());
  data.faces = scan.F;

  fs::path truth = ground_truth;
  if (truth.empty() && fs::exists(data.capture_dir / "ground_truth" / "vertices.npy"))
    truth = data.capture_dir / "ground_truth";
  if (truth.empty()) {
    data.ground_truth_note = "The capture has no ground_truth/ folder.";
  } else {
    try {
      data.ground_truth = EvaluateRun(out_dir, truth, data.scan);
    } catch (const std::invalid_argument& e) {
      // A report is still worth having when the truth belongs to another scan or frame range.
      data.ground_truth_note = Concat("Ground truth not used: ", e.what());
      if (!ground_truth.empty()) throw;  // asked for explicitly: a mismatch is an error
    }
  }
  return data;
}

ReportSummary SummarizeReport(const ReportData& data) {
  ReportSummary s;
  const RunMetrics& m = data.metrics;
  s.frames = static_cast<int>(data.frames.size());
  s.features = m.features;
  s.selected = m.selected;
  s.mean_confidence = m.mean_confidence;
  for (const FrameMetrics& f : m.frames) {
    s.overlap += f.overlap;
    s.volume_change += std::abs(f.volume_change);
    s.triangle_quality += f.triangle_quality;
    s.triangle_quality_change += f.triangle_quality_change;
  }
  const double n = std::max<size_t>(1, m.frames.size());
  s.overlap /= n, s.volume_change /= n, s.triangle_quality /= n, s.triangle_quality_change /= n;
  if (data.ground_truth) s.error_mean = data.ground_truth->mean, s.error_p95 = data.ground_truth->p95;
  return s;
}

size_t WriteReport(const ReportData& data, const fs::path& html, const ReportOptions& options) {
  std::string why;
  if (!options.Check(&why)) ThrowInvalid("report options: ", why);
  std::optional<Capture> capture;
  std::string capture_problem;
  try {
    CaptureOptions open;
    open.check_frame_sizes = false;  // the run checked them; only the pictured frames are read
    open.trim = true;                // the run's frames exist in every camera, trimmed or not
    capture = OpenCapture(data.capture_dir, open);
  } catch (const std::exception& e) {
    capture_problem = e.what();
  }
  std::vector<std::string> cameras;
  if (capture)
    for (const Camera& c : capture->calibration.cameras) cameras.push_back(c.name);

  const std::string name = data.capture_dir.filename().empty()
                               ? data.capture_dir.parent_path().filename().string()
                               : data.capture_dir.filename().string();
  // T_DIST and the flow in the heading (and the tab's title) tell apart the pages of runs
  // that differ in them.
  std::string heading = "MeshCap report: " + name, choices;
  if (const std::string* t_dist = Setting(data, "t-dist")) choices += "T_DIST " + *t_dist;
  if (const std::string* flow = Setting(data, "flow"))
    choices += (choices.empty() ? "" : ", ") + ("flow " + *flow);
  if (!choices.empty()) heading += " (" + choices + ")";
  const ReportSummary summary = SummarizeReport(data);
  std::ostringstream out;
  out << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>"
      << Escape(heading) << "</title>\n" << kStyle << "</head>\n<body>\n<h1>"
      << Escape(heading) << "</h1>\n<p class=\"note\">capture " << Escape(data.capture_dir.string())
      << "<br>scan " << Escape(data.scan.string()) << "<br>output "
      << Escape(fs::absolute(data.out_dir).string()) << "</p>\n";

  out << "<h2>Summary (the paper's Table 1)</h2>\n" << SummaryTable(summary, name)
      << "<p class=\"note\">FEAT: 3D trajectories found; CV: mean confidence of their known "
         "positions; OVLP: multi-view silhouette overlap; VOL: mean |volume change| against the "
         "scan; QLT: mean Frobenius-norm distortion of the triangles (0 = equilateral) and its "
         "mean change per triangle against the scan.";
  if (!data.ground_truth) out << " " << Escape(data.ground_truth_note);
  out << "</p>\n";
  if (!data.metrics.timing.empty()) {
    out << "<table><tr><th>stage</th>";
    for (const auto& [stage, seconds] : data.metrics.timing) out << "<th>" << Escape(stage) << "</th>";
    out << "</tr><tr><td>seconds</td>";
    for (const auto& [stage, seconds] : data.metrics.timing) out << "<td>" << Fixed(seconds, 2) << "</td>";
    out << "</tr></table>\n";
  }
  for (const std::string& w : data.warnings) out << "<p class=\"note\">warning: " << Escape(w) << "</p>\n";
  out << SettingsSection(data);

  out << "<h2>Silhouette overlap (Fig. 6)</h2>\n";
  if (data.metrics.frames.empty())
    out << "<p>metrics.json has no per-frame measures (run without measuring).</p>\n";
  else
    out << OverlapPlot(data, cameras) << "\n";

  if (data.ground_truth) {
    out << "<h2>Error against ground truth</h2>\n" << ErrorPlot(*data.ground_truth) << "\n";
    const PointError& t = data.ground_truth->selected_tracks;
    out << "<p class=\"note\">Constraint tracks: " << t.count
        << " positions, distance to the true surface median " << Fixed(1000 * t.median, 1)
        << " mm, p95 " << Fixed(1000 * t.p95, 1) << " mm. All tracks: median "
        << Fixed(1000 * data.ground_truth->all_tracks.median, 1) << " mm, p95 "
        << Fixed(1000 * data.ground_truth->all_tracks.p95, 1) << " mm.</p>\n";
    const TruthMetrics& truth = data.ground_truth->truth;
    if (truth.measured)
      out << "<p class=\"note\">Against the exact masks: overlap " << Fixed(truth.overlap, 3)
          << " (the true mesh " << Fixed(truth.truth_overlap, 3)
          << "). The true mesh against the scan: volume change "
          << Fixed(100 * truth.truth_volume_change, 1) << " %, triangle quality change "
          << Fixed(truth.truth_triangle_quality_change, 3)
          << " (what the capture lets these measures reach).</p>\n";
  }

  out << "<h2>Track confidence</h2>\n" << ConfidencePlot(data, options.histogram_bins);

  out << "<h2>Input, reprojected model and tracks (Fig. 4, 5)</h2>\n";
  if (!capture) {
    out << "<p>No pictures: the capture could not be opened (" << Escape(capture_problem)
        << ").</p>\n";
  } else {
    FrameReaderOptions reader_options;
    reader_options.cache_bytes = 0;
    FrameReader reader(*capture, reader_options);
    const int camera_count = static_cast<int>(capture->cameras.size());
    const int shown_cameras = std::min(options.shown_cameras, camera_count);
    for (int row : ShownRows(static_cast<int>(data.frames.size()), options.shown_frames))
      for (int k = 0; k < shown_cameras; ++k)
        out << Pictures(data, *capture, reader, row, k * camera_count / shown_cameras, options);
  }
  // Records every image's decoded size on <body data-images>, so a headless browser (the
  // report's test) can tell that all of them loaded.
  out << "<script>window.addEventListener('load', function () { document.body.dataset.images = "
         "Array.from(document.images, function (i) { return i.naturalWidth + 'x' + "
         "i.naturalHeight; }).join(' '); });</script>\n</body></html>\n";

  const std::string page = out.str();
  WriteFileAtomically(html, page);
  return page.size();
}

}  // namespace meshcap
