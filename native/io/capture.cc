#include "io/capture.h"

#include <algorithm>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>

#include "io/frame_reader.h"
#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<fs::path> SortedImages(const fs::path& folder) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder))
    if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  return files;
}

std::optional<fs::path> FindWithExtension(const fs::path& folder, const std::string& stem,
                                          bool video) {
  if (!fs::is_directory(folder)) return std::nullopt;
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file() || entry.path().stem() != stem) continue;
    if (video ? IsVideoFile(entry.path()) : IsImageFile(entry.path()))
      found.push_back(entry.path());
  }
  if (found.empty()) return std::nullopt;
  std::sort(found.begin(), found.end());
  return found.front();
}

void CheckImageSize(const fs::path& file, const Camera& camera, const std::string& what) {
  std::string problem;
  const cv::Mat image = DecodeImageFile(file, cv::IMREAD_UNCHANGED, &problem);
  if (image.empty())
    ThrowInvalid(file.string(), ": camera '", camera.name, "': cannot read ", what, " (",
                 problem, ")");
  if (image.cols != camera.width || image.rows != camera.height)
    ThrowInvalid(file.string(), ": camera '", camera.name, "': ", what, " is ", image.cols, "x",
                 image.rows, " but calibration.json says ", camera.width, "x", camera.height);
}

int VideoFrameCount(const fs::path& video, const Camera& camera, bool check_size,
                    bool decode_count) {
  cv::VideoCapture reader(video.string(), cv::CAP_FFMPEG);
  if (!reader.isOpened())
    ThrowInvalid(video.string(), ": camera '", camera.name, "': cannot open the video");
  int count = static_cast<int>(reader.get(cv::CAP_PROP_FRAME_COUNT));
  bool have_first = false;
  if (check_size) {
    cv::Mat first;
    if (!reader.read(first) || first.empty())
      ThrowInvalid(video.string(), ": camera '", camera.name, "': frame 0: cannot decode");
    if (first.cols != camera.width || first.rows != camera.height)
      ThrowInvalid(video.string(), ": camera '", camera.name, "': frames are ", first.cols, "x",
                   first.rows, " but calibration.json says ", camera.width, "x", camera.height);
    have_first = true;
  }
  if (decode_count) {
    count = have_first ? 1 : 0;
    while (reader.grab()) ++count;
  }
  if (count <= 0)
    ThrowInvalid(video.string(), ": camera '", camera.name, "': the video has no frames");
  return count;
}

}  // namespace

bool IsImageFile(const fs::path& path) {
  const std::string ext = Lower(path.extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

bool IsVideoFile(const fs::path& path) {
  const std::string ext = Lower(path.extension().string());
  return ext == ".mp4" || ext == ".avi" || ext == ".mkv" || ext == ".mov";
}

int Capture::CameraIndex(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  ThrowInvalid(root.string(), ": no camera named '", name, "'");
}

Capture OpenCapture(const fs::path& root, const CaptureOptions& options) {
  if (!fs::is_directory(root)) ThrowInvalid(root.string(), ": not a capture folder");
  Capture capture;
  capture.root = root;
  const fs::path calibration_file = root / "calibration.json";
  if (!fs::is_regular_file(calibration_file))
    ThrowInvalid(calibration_file.string(), ": missing (every capture needs calibration.json)");
  capture.calibration = ReadCalibrationJson(calibration_file);
  capture.warnings = capture.calibration.warnings;

  const fs::path cameras_dir = root / "cameras";
  if (!fs::is_directory(cameras_dir))
    ThrowInvalid(cameras_dir.string(), ": missing (one folder or video per camera goes here)");

  // Anything under cameras/ that no calibrated camera claims is an error, not silently ignored.
  std::set<std::string> calibrated;
  for (const Camera& camera : capture.calibration.cameras) calibrated.insert(camera.name);
  for (const auto& entry : fs::directory_iterator(cameras_dir)) {
    const bool is_frames = entry.is_directory();
    const bool is_video = entry.is_regular_file() && IsVideoFile(entry.path());
    if (!is_frames && !is_video) continue;
    const std::string name = is_frames ? entry.path().filename().string()
                                       : entry.path().stem().string();
    if (!calibrated.count(name))
      ThrowInvalid(entry.path().string(), ": camera '", name,
                   "' has frames but no calibration in ", calibration_file.string());
  }

  for (const Camera& camera : capture.calibration.cameras) {
    CameraSource source;
    source.name = camera.name;
    const fs::path folder = cameras_dir / camera.name;
    const auto video = FindWithExtension(cameras_dir, camera.name, /*video=*/true);
    if (fs::is_directory(folder)) {
      source.kind = FrameSourceKind::kImageFolder;
      source.frames = SortedImages(folder);
      if (source.frames.empty())
        ThrowInvalid(folder.string(), ": camera '", camera.name, "': no PNG or JPEG frames");
      source.frame_count = static_cast<int>(source.frames.size());
      if (options.check_frame_sizes) CheckImageSize(source.frames.front(), camera, "frame 0");
    } else if (video) {
      source.kind = FrameSourceKind::kVideo;
      source.video = *video;
      source.frame_count = VideoFrameCount(*video, camera, options.check_frame_sizes,
                                            options.count_video_frames);
    } else {
      ThrowInvalid(cameras_dir.string(), ": camera '", camera.name,
                   "' is calibrated but has no frame folder or video (expected ",
                   folder.string(), "/ or ", folder.string(), ".mp4)");
    }

    source.background = FindWithExtension(root / "backgrounds", camera.name, /*video=*/false);
    if (source.background && options.check_frame_sizes)
      CheckImageSize(*source.background, camera, "background plate");

    const fs::path mask_folder = root / "masks" / camera.name;
    if (fs::is_directory(mask_folder)) {
      source.masks = SortedImages(mask_folder);
      if (source.masks.size() != static_cast<size_t>(source.frame_count))
        ThrowInvalid(mask_folder.string(), ": camera '", camera.name, "' has ",
                     source.masks.size(), " masks for ", source.frame_count, " frames");
      if (options.check_frame_sizes) CheckImageSize(source.masks.front(), camera, "mask 0");
    }
    capture.cameras.push_back(std::move(source));
  }

  // Frame counts must agree across cameras.
  int shortest = capture.cameras.front().frame_count;
  bool differ = false;
  for (const CameraSource& source : capture.cameras) {
    differ |= source.frame_count != shortest;
    shortest = std::min(shortest, source.frame_count);
  }
  if (differ) {
    std::string counts;
    for (const CameraSource& source : capture.cameras)
      counts += Concat(counts.empty() ? "" : ", ", source.name, ": ", source.frame_count);
    if (!options.trim)
      ThrowInvalid(cameras_dir.string(), ": cameras have different frame counts (", counts,
                   "); trim to the shortest with --trim (Trim Cameras in Blender, trim=True in Python)");
    capture.warnings.push_back(
        Concat("cameras have different frame counts (", counts, "); trimmed to ", shortest));
    for (CameraSource& source : capture.cameras) {
      if (source.kind == FrameSourceKind::kImageFolder) source.frames.resize(shortest);
      if (!source.masks.empty()) source.masks.resize(shortest);
    }
  }
  capture.frame_count = shortest;

  for (const char* scan : {"scan.obj", "scan.ply"}) {
    if (fs::is_regular_file(root / scan)) {
      capture.scan = root / scan;
      break;
    }
  }
  capture.has_ground_truth = fs::is_directory(root / "ground_truth");
  return capture;
}

}  // namespace meshcap
