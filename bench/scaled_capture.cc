#include "scaled_capture.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "io/capture.h"
#include "io/frame_reader.h"

namespace meshcap::bench {

namespace fs = std::filesystem;

int PingPongFrame(int i, int n) {
  if (n <= 1) return 0;
  const int period = 2 * (n - 1);
  const int k = i % period;
  return k < n ? k : period - k;
}

std::vector<int> ParseIndexList(const std::string& text) {
  std::vector<int> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    size_t used = 0;
    int value = -1;
    try {
      value = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || value < 0)
      throw std::invalid_argument("'" + text + "': expected camera indices like 0,2,4,6");
    out.push_back(value);
  }
  if (out.empty()) throw std::invalid_argument("'" + text + "': no camera index");
  return out;
}

namespace {

cv::Mat Resized(const cv::Mat& image, cv::Size size) {
  if (image.size() == size) return image;
  cv::Mat out;
  const int interpolation = size.width > image.cols ? cv::INTER_CUBIC : cv::INTER_AREA;
  cv::resize(image, out, size, 0, 0, interpolation);
  return out;
}

void WriteBytes(const fs::path& path, const std::vector<uchar>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::invalid_argument(path.string() + ": cannot write");
}

}  // namespace

void WriteScaledCapture(const fs::path& source, const fs::path& out,
                        const ScaledCaptureOptions& options) {
  const Capture capture = OpenCapture(source, {.trim = true});
  FrameReader reader(capture, {.cache_bytes = 0});
  std::vector<int> cameras = options.cameras;
  if (cameras.empty())
    for (int c = 0; c < reader.camera_count(); ++c) cameras.push_back(c);
  for (int c : cameras) {
    if (c >= reader.camera_count()) {
      throw std::invalid_argument(source.string() + ": camera index " + std::to_string(c) +
                                  " but the capture has " + std::to_string(reader.camera_count()) +
                                  " cameras");
    }
  }
  if (cameras.size() < 2) throw std::invalid_argument("a capture needs at least two cameras");
  const int source_frames = capture.frame_count;
  const int frames = options.frames > 0 ? options.frames : source_frames;

  std::ifstream calibration_in(source / "calibration.json");
  const nlohmann::json calibration = nlohmann::json::parse(calibration_in);
  nlohmann::json out_calibration = calibration;
  out_calibration["cameras"] = nlohmann::json::array();

  fs::remove_all(out);
  fs::create_directories(out / "cameras");
  for (int c : cameras) {
    nlohmann::json camera = calibration["cameras"][c];
    const std::string name = camera["name"];
    const int width = camera["width"], height = camera["height"];
    const int out_width = options.size > 0 ? options.size : width;
    const int out_height = options.size > 0
                               ? static_cast<int>(std::lround(double(height) * out_width / width))
                               : height;
    const double sx = double(out_width) / width, sy = double(out_height) / height;
    // Pixel centres at integers: x' = s (x + 0.5) - 0.5.
    for (int col = 0; col < 3; ++col) {
      camera["K"][0][col] = camera["K"][0][col].get<double>() * sx;
      camera["K"][1][col] = camera["K"][1][col].get<double>() * sy;
    }
    camera["K"][0][2] = camera["K"][0][2].get<double>() + 0.5 * sx - 0.5;
    camera["K"][1][2] = camera["K"][1][2].get<double>() + 0.5 * sy - 0.5;
    camera["width"] = out_width;
    camera["height"] = out_height;
    out_calibration["cameras"].push_back(camera);
    const cv::Size size(out_width, out_height);

    // Each source frame is resized and encoded once, then written wherever the ping-pong shows it.
    std::vector<std::vector<uchar>> encoded(source_frames);
    const fs::path dir = out / "cameras" / name;
    fs::create_directories(dir);
    for (int f = 0; f < frames; ++f) {
      const int s = PingPongFrame(f, source_frames);
      if (encoded[s].empty()) {
        cv::imencode(".jpg", Resized(reader.Frame(c, s), size), encoded[s],
                     {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality});
      }
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.jpg", f);
      WriteBytes(dir / file, encoded[s]);
    }
    if (reader.HasBackground(c)) {
      fs::create_directories(out / "backgrounds");
      cv::imwrite((out / "backgrounds" / (name + ".png")).string(),
                  Resized(reader.Background(c), size));
    }
  }
  std::ofstream(out / "calibration.json") << out_calibration.dump(2) << "\n";

  if (options.copy_scan && capture.scan) {
    const fs::path scan = *capture.scan;
    fs::copy_file(scan, out / scan.filename());
    // An OBJ's material and texture, so Blender shows the same scan.
    for (const auto& entry : fs::directory_iterator(scan.parent_path())) {
      const std::string ext = entry.path().extension().string();
      if (entry.path().stem() == scan.stem() && ext == ".mtl")
        fs::copy_file(entry.path(), out / entry.path().filename());
      if (entry.path().filename().string().rfind(scan.stem().string() + "_", 0) == 0)
        fs::copy_file(entry.path(), out / entry.path().filename());
    }
  }
}

}  // namespace meshcap::bench
