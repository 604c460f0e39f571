#include "io/capture.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>

#include "io/calibration_import.h"
#include "io/frame_reader.h"
#include "io/video_file.h"
#include "util/error.h"
#include "util/nearest_name.h"

namespace meshcap {

namespace fs = std::filesystem;

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Names starting with '.' are not frames, plates or masks (macOS's "._000003.jpg" resource
// forks, ".DS_Store", editors' temporary files).
bool IsHidden(const fs::path& path) {
  const std::string name = path.filename().string();
  return !name.empty() && name[0] == '.';
}

// A file name split around its number: "take2_000017.jpg" -> "take2_", "000017", "", ".jpg".
struct NumberedName {
  std::string prefix, digits, suffix, extension;
  long long number = 0;
};

// A stem cut into runs of digits and of other characters: "take2_017" -> "take", "2", "_", "017".
std::vector<std::string> Runs(const std::string& stem) {
  std::vector<std::string> runs;
  for (size_t i = 0; i < stem.size();) {
    const bool digit = std::isdigit(static_cast<unsigned char>(stem[i]));
    size_t j = i;
    while (j < stem.size() && bool(std::isdigit(static_cast<unsigned char>(stem[j]))) == digit)
      ++j;
    runs.push_back(stem.substr(i, j - i));
    i = j;
  }
  return runs;
}

bool IsDigits(const std::string& run) {
  return !run.empty() && std::isdigit(static_cast<unsigned char>(run[0]));
}

// When the stems of `files` differ only by one run of digits (the same runs elsewhere), each
// file's name split around that run; for one file, around its last run of digits. Empty when
// the names differ otherwise or carry no number.
std::vector<NumberedName> SplitNumbers(const std::vector<fs::path>& files) {
  std::vector<std::vector<std::string>> runs;
  for (const fs::path& file : files) runs.push_back(Runs(file.stem().string()));
  const std::vector<std::string>& first = runs.front();
  int varying = -1, last_digits = -1;
  for (size_t k = 0; k < first.size(); ++k) {
    if (IsDigits(first[k])) last_digits = static_cast<int>(k);
    for (const auto& other : runs) {
      if (other.size() != first.size() || IsDigits(other[k]) != IsDigits(first[k])) return {};
      if (other[k] == first[k]) continue;
      if (!IsDigits(first[k]) || (varying >= 0 && varying != static_cast<int>(k))) return {};
      varying = static_cast<int>(k);
    }
  }
  if (varying < 0) varying = last_digits;
  if (varying < 0) return {};
  std::vector<NumberedName> names;
  for (size_t i = 0; i < files.size(); ++i) {
    NumberedName name;
    for (int k = 0; k < static_cast<int>(runs[i].size()); ++k)
      (k < varying ? name.prefix : k > varying ? name.suffix : name.digits) += runs[i][k];
    name.extension = files[i].extension().string();
    if (name.digits.size() > 18) return {};
    name.number = std::stoll(name.digits);
    names.push_back(std::move(name));
  }
  return names;
}

// The file name `like` would have with `number`, zero-padded to as many digits as `like`'s.
std::string NameWithNumber(const NumberedName& like, long long number) {
  std::string digits = std::to_string(number);
  if (digits.size() < like.digits.size()) digits.insert(0, like.digits.size() - digits.size(), '0');
  return like.prefix + digits + like.suffix + like.extension;
}

// A symbolic link whose target does not exist stands for a frame, plate, mask or video that is
// not there: named, not skipped as if there were no such file.
void RefuseBrokenLink(const fs::directory_entry& entry, const std::string& camera,
                      const std::string& what) {
  std::error_code error;
  if (!entry.is_symlink(error) || fs::exists(entry.path(), error)) return;
  const fs::path target = fs::read_symlink(entry.path(), error);
  ThrowInvalid(entry.path().string(), ": camera '", camera, "': broken symbolic link (to ",
               target.string(), ", which does not exist): cannot read this ", what);
}

// The image files of a frame or mask folder, in frame order.
struct ImageSequence {
  std::vector<fs::path> files;
  // When every name carries a number and the names differ only by it ("000007.jpg", "7.jpg",
  // "take_7_left.png"): each file's number, and `files` are in that order. Empty otherwise.
  std::vector<long long> numbers;
  std::vector<NumberedName> names;

  bool numbered() const { return !numbers.empty(); }
  std::string FirstName() const { return files.front().filename().string(); }
  std::string LastName() const { return files.back().filename().string(); }
};

// Lists `folder`'s PNG and JPEG files for camera `camera`; `what` is "frame" or "mask".
//
// Order: when the names differ only by their number, by that number (natural order: 9.jpg before
// 10.jpg; the same as sorting by file name for zero-padded names); otherwise by file name
// (SPEC.md section 1). Gaps in the numbers are judged against the other cameras (CheckGaps).
// Throws naming the folder, the camera and the file for a number used twice, and for a symbolic
// link whose target does not exist.
ImageSequence ListImages(const fs::path& folder, const std::string& camera, const char* what) {
  ImageSequence sequence;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (IsHidden(entry.path()) || !IsImageFile(entry.path())) continue;
    RefuseBrokenLink(entry, camera, what);
    if (entry.is_regular_file()) sequence.files.push_back(entry.path());
  }
  std::sort(sequence.files.begin(), sequence.files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  if (sequence.files.empty()) return sequence;

  const std::vector<NumberedName> names = SplitNumbers(sequence.files);
  if (names.empty()) return sequence;

  std::vector<size_t> order(names.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return names[a].number < names[b].number; });
  std::vector<fs::path> files;
  for (size_t i : order) {
    files.push_back(sequence.files[i]);
    sequence.names.push_back(names[i]);
    sequence.numbers.push_back(names[i].number);
  }
  sequence.files = std::move(files);

  for (size_t i = 1; i < sequence.files.size(); ++i)
    if (sequence.numbers[i] == sequence.numbers[i - 1])
      ThrowInvalid(folder.string(), ": camera '", camera, "': ",
                   sequence.files[i - 1].filename().string(), " and ",
                   sequence.files[i].filename().string(), " are both ", what, " number ",
                   sequence.numbers[i], " (one file per ", what, ")");
  return sequence;
}

// A gap in a camera's numbers shifts every later frame of that camera against the others when
// another camera has the missing number: refused, naming it. Numbers skipped by every camera
// that spans them (a render with a frame step, frames deleted alike) shift nothing: a warning,
// since a frame's index is its position. `folders[i]` is camera i's frame (or mask) folder,
// `sequences[i]` its listing (unnumbered ones take no part).
// Only the first `checked` sequences are judged (the rest only hold numbers), all by default.
void CheckGaps(const std::vector<fs::path>& folders, const std::vector<std::string>& cameras,
               const std::vector<const ImageSequence*>& sequences, const char* what,
               std::vector<std::string>* warnings, size_t checked = SIZE_MAX) {
  const bool frames = std::string(what) == "frame";
  for (size_t c = 0; c < std::min(checked, sequences.size()); ++c) {
    const ImageSequence* sequence = sequences[c];
    if (!sequence || !sequence->numbered()) continue;
    int gaps = 0;
    std::string first_gap;
    for (size_t i = 1; i < sequence->numbers.size(); ++i) {
      const long long previous = sequence->numbers[i - 1], next = sequence->numbers[i];
      if (next == previous + 1) continue;
      // Another camera holding a number of the gap: this camera is shifted from here on.
      long long held = -1;
      std::string holder;
      for (size_t o = 0; o < sequences.size() && held < 0; ++o) {
        if (o == c || !sequences[o] || !sequences[o]->numbered()) continue;
        const std::vector<long long>& numbers = sequences[o]->numbers;
        const auto it = std::upper_bound(numbers.begin(), numbers.end(), previous);
        if (it != numbers.end() && *it < next) {
          held = *it;
          holder = cameras[o];
        }
      }
      const NumberedName& like = sequence->names[i - 1];
      const std::string before = sequence->files[i - 1].filename().string();
      const std::string after = sequence->files[i].filename().string();
      const long long missing = next - previous - 1;
      const std::string span =
          missing == 1 ? Concat(what, " ", i, " (", NameWithNumber(like, previous + 1),
                                ") is missing")
                       : Concat(what, "s ", i, " to ", i + missing - 1, " (",
                                NameWithNumber(like, previous + 1), " to ",
                                NameWithNumber(like, next - 1), ") are missing");
      if (held >= 0)
        ThrowInvalid(folders[c].string(), ": camera '", cameras[c], "': ", span, ": ",
                     cameras[c], frames ? " goes" : "'s masks go", " from ", before, " to ",
                     after, " while ", holder, " has number ", held, " (every later ", what,
                     " would be shifted against the other cameras)");
      if (gaps++ == 0)
        first_gap = Concat("numbers ", previous + 1, " to ", next - 1, " are skipped (", before,
                           " is followed by ", after, ")");
    }
    if (gaps > 0)
      warnings->push_back(Concat(folders[c].string(), ": camera '", cameras[c], "': ", gaps,
                                 " gap", gaps == 1 ? "" : "s", " in the ", what,
                                 " numbers that no other camera fills, the first: ", first_gap,
                                 " (a ", what, "'s index is its position)"));
  }
}

// The image files of `folder` (not hidden) named <stem>.png|.jpg|.jpeg, sorted; none when
// `folder` does not exist.
std::vector<fs::path> ImagesWithStem(const fs::path& folder, const std::string& stem,
                                     const std::string& what) {
  std::vector<fs::path> found;
  if (!fs::is_directory(folder)) return found;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (IsHidden(entry.path()) || entry.path().stem() != stem || !IsImageFile(entry.path()))
      continue;
    RefuseBrokenLink(entry, stem, what);
    if (entry.is_regular_file()) found.push_back(entry.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

// Milliseconds as seconds with 3 decimals: "4.080".
std::string FormatSeconds(double ms) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f", ms / 1000.0);
  return text;
}

std::string JoinPaths(const std::vector<fs::path>& paths) {
  std::string out;
  for (size_t i = 0; i < paths.size(); ++i)
    out += Concat(i == 0 ? "" : i + 1 == paths.size() ? " and " : ", ", paths[i].string());
  return out;
}

void CheckImageSize(const fs::path& file, const Camera& camera, const std::string& what) {
  std::string problem;
  const cv::Mat image = DecodeImageFile(file, cv::IMREAD_UNCHANGED, &problem);
  if (image.empty())
    ThrowInvalid(file.string(), ": camera '", camera.name, "': cannot read ", what, " (",
                 problem, ")");
  if (image.cols != camera.width || image.rows != camera.height)
    ThrowInvalid(file.string(), ": camera '", camera.name, "': ", what, " is ", image.cols, "x",
                 image.rows, " but calibration.json says ", camera.width, "x", camera.height,
                 ResizeHint(what, image.cols, image.rows, camera));
}

struct VideoCount {
  int frames = 0;    // decoded (or declared, when not decoding)
  // CAP_PROP_FRAME_COUNT, what the container says, counted from the video's first timestamp
  // (DeclaredFramesFromStart).
  int declared = 0;
  double fps = 0;    // CAP_PROP_FPS, the rate OpenCV seeks by
  // The first frame whose timestamp is not its index over `fps` (-1: none or not decoded), its
  // time and where the rate puts it, milliseconds.
  int off_rate = -1;
  double off_ms = 0, expected_ms = 0;
};

VideoCount VideoFrameCount(const fs::path& video, const Camera& camera, bool check_size,
                           bool decode_count) {
  cv::VideoCapture reader;
  if (!OpenVideo(&reader, video)) {
    std::error_code error;
    const auto bytes = fs::file_size(video, error);
    // A copy cut short loses an MP4's index (its moov atom, written last): nothing opens.
    ThrowInvalid(video.string(), ": camera '", camera.name, "': cannot open the video",
                 !error && bytes == 0
                     ? std::string(" (empty file, 0 bytes)")
                     : Concat(" (", error ? std::string("unreadable") : Concat(bytes, " bytes"),
                              ": not a video OpenCV's FFmpeg backend reads, or cut short; an MP4 "
                              "or MOV cut before its index, written at its end, cannot be "
                              "opened)"));
  }
  VideoCount count;
  count.fps = reader.get(cv::CAP_PROP_FPS);
  count.declared = DeclaredFramesFromStart(video, count.fps)
                       .value_or(static_cast<int>(reader.get(cv::CAP_PROP_FRAME_COUNT)));
  count.frames = count.declared;
  bool have_first = false;
  if (check_size) {
    cv::Mat first;
    if (!reader.read(first) || first.empty())
      ThrowInvalid(video.string(), ": camera '", camera.name, "': frame 0: cannot decode");
    if (first.cols != camera.width || first.rows != camera.height)
      ThrowInvalid(video.string(), ": camera '", camera.name, "': frames are ", first.cols, "x",
                   first.rows, " but calibration.json says ", camera.width, "x", camera.height,
                   ResizeHint("frame", first.cols, first.rows, camera));
    have_first = true;
  }
  if (decode_count) {
    // OpenCV seeks to frame n by time (n / fps) and numbers the frames it lands on by their
    // timestamps: a seek is exact only when each frame's time is its index over the rate.
    double first_ms = 0;
    auto note = [&](int index, double ms) {
      if (index == 0) first_ms = ms;
      // 0 is what OpenCV reports for a frame without a timestamp (a codec's delayed last
      // frames): nothing to judge.
      if (index == 0 || ms == 0 || count.off_rate >= 0) return;
      const double expected = first_ms + index * 1000.0 / count.fps;
      if (!(count.fps > 0) || std::llround((ms - first_ms) * count.fps / 1000.0) != index) {
        count.off_rate = index;
        count.off_ms = ms;
        count.expected_ms = expected;
      }
    };
    count.frames = 0;
    if (have_first) note(count.frames++, reader.get(cv::CAP_PROP_POS_MSEC));
    while (reader.grab()) note(count.frames++, reader.get(cv::CAP_PROP_POS_MSEC));
  }
  if (count.frames <= 0)
    ThrowInvalid(video.string(), ": camera '", camera.name, "': the video has no frames");
  return count;
}

// What OpenCapture keeps about a camera beyond its CameraSource.
struct SourceDetail {
  ImageSequence frames;  // image folders
  VideoCount video;      // videos
};

// Where a video's decoding stopped short of the count its container declares ("" otherwise).
std::string DecodingStopped(const CameraSource& source, const SourceDetail& detail) {
  // A variable frame rate's declared count is its duration at the nominal rate, not a count.
  if (source.kind != FrameSourceKind::kVideo || !source.video_seekable ||
      detail.video.frames >= detail.video.declared)
    return "";
  return Concat(source.video.string(), ": camera '", source.name, "': decoding stopped at frame ",
                detail.video.frames, " of the expected ", detail.video.declared,
                ", the count its container declares: the video is cut short or corrupt there");
}

// "cam03 ends at cam03/000022.jpg", or at a video's last frame.
std::string LastFrameText(const CameraSource& source, const SourceDetail& detail) {
  if (source.kind == FrameSourceKind::kImageFolder)
    return Concat(source.name, " ends at ", source.name, "/", detail.frames.LastName());
  const std::string stopped = DecodingStopped(source, detail);
  if (!stopped.empty()) return Concat(source.name, " ends at frame ", source.frame_count - 1,
                                      " (", stopped, ")");
  return Concat(source.name, " ends at frame ", source.frame_count - 1, " of ",
                source.video.filename().string());
}

// Which mask is missing (or extra) when a camera's mask count differs from its frame count.
// Masks pair with frames by position, so the first missing is mask <count of masks>: named by
// the masks' numbering, with the frame it was for.
std::string MaskCountDetail(const ImageSequence& masks, const CameraSource& source,
                            const SourceDetail& detail) {
  const size_t have = masks.files.size(), want = static_cast<size_t>(source.frame_count);
  if (have == 0) return ": no PNG or JPEG masks";
  const bool folder = source.kind == FrameSourceKind::kImageFolder;
  const std::string frames =
      folder ? Concat(" (frames ", detail.frames.FirstName(), " to ", detail.frames.LastName(), ")")
             : std::string();
  if (have > want)
    return Concat(": mask ", want, " (", masks.files[want].filename().string(),
                  ") is the first with no frame", frames);
  const std::string name =
      masks.numbered()
          ? Concat(" (", NameWithNumber(masks.names.back(), masks.numbers.back() + 1), ")")
          : std::string();
  const std::string frame =
      folder ? Concat(", for frame ", source.frames[have].filename().string()) : std::string();
  return Concat(": mask ", have, name, " is the first missing", frame, "; the masks go from ",
                masks.FirstName(), " to ", masks.LastName(), frames);
}

// The camera `name` likely means (cam3 for cam03, Cam1 for cam1), or "". Names whose numbers
// differ are other cameras, however close (cam9 is not cam0).
std::string NearestCameraName(const std::string& name, const std::vector<std::string>& cameras) {
  auto numbers = [](const std::string& text) {
    std::vector<long> found;
    for (size_t i = 0; i < text.size();) {
      if (!std::isdigit(static_cast<unsigned char>(text[i]))) { ++i; continue; }
      size_t end = i;
      while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
      found.push_back(std::stol(text.substr(i, std::min<size_t>(end - i, 12))));
      i = end;
    }
    return found;
  };
  std::vector<std::string> same_numbers;
  for (const std::string& camera : cameras)
    if (numbers(camera) == numbers(name)) same_numbers.push_back(camera);
  return NearestName(name, same_numbers);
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
  std::vector<std::string> names;
  std::string listed;
  for (const CameraSource& camera : cameras) {
    listed += Concat(names.empty() ? "" : ", ", camera.name);
    names.push_back(camera.name);
  }
  const std::string guess = NearestCameraName(name, names);
  ThrowInvalid(root.string(), ": no camera named '", name, "'",
               guess.empty() ? Concat(" (the cameras: ", listed, ")")
                             : Concat(" (did you mean '", guess, "'?)"));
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

  // Anything under cameras/ that no calibrated camera claims is an error, not silently ignored;
  // so is a camera with two sources (a folder and a video, or two videos).
  std::set<std::string> calibrated;
  for (const Camera& camera : capture.calibration.cameras) calibrated.insert(camera.name);
  std::map<std::string, std::vector<fs::path>> sources;
  std::vector<fs::path> unclaimed;
  for (const auto& entry : fs::directory_iterator(cameras_dir)) {
    if (IsHidden(entry.path())) continue;
    const std::string stem = IsVideoFile(entry.path()) ? entry.path().stem().string()
                                                       : entry.path().filename().string();
    if (calibrated.count(stem)) RefuseBrokenLink(entry, stem, "camera's frames");
    const bool is_frames = entry.is_directory();
    const bool is_video = entry.is_regular_file() && IsVideoFile(entry.path());
    if (!is_frames && !is_video) continue;
    const std::string name = is_frames ? entry.path().filename().string()
                                       : entry.path().stem().string();
    if (calibrated.count(name)) sources[name].push_back(entry.path());
    else unclaimed.push_back(entry.path());
  }
  // A misspelt folder (cam3 for cam03) is named with the calibrated camera it likely is.
  std::vector<std::string> without_frames;
  for (const std::string& name : calibrated)
    if (!sources.count(name)) without_frames.push_back(name);
  if (!unclaimed.empty()) {
    const fs::path first = *std::min_element(unclaimed.begin(), unclaimed.end());
    const std::string name =
        IsVideoFile(first) ? first.stem().string() : first.filename().string();
    const std::string guess = NearestCameraName(name, without_frames);
    ThrowInvalid(first.string(), ": camera '", name, "' has frames but no calibration in ",
                 calibration_file.string(),
                 guess.empty() ? std::string()
                               : Concat(" (did you mean '", guess,
                                        "'? It is calibrated and has no frames)"));
  }
  const std::vector<std::string> calibrated_names(calibrated.begin(), calibrated.end());
  auto did_you_mean = [&](const std::string& name) {
    const std::string guess = NearestCameraName(name, calibrated_names);
    return guess.empty() ? std::string() : Concat(" (did you mean '", guess, "'?)");
  };
  for (auto& [name, paths] : sources) {
    std::sort(paths.begin(), paths.end());
    if (paths.size() > 1)
      ThrowInvalid(cameras_dir.string(), ": camera '", name, "' has ", paths.size(),
                   " sources of frames: ", JoinPaths(paths), " (keep one)");
  }

  // backgrounds/ and masks/ entries for no calibrated camera are ignored, with a warning.
  const fs::path backgrounds_dir = root / "backgrounds", masks_dir = root / "masks";
  if (fs::is_directory(backgrounds_dir))
    for (const auto& entry : fs::directory_iterator(backgrounds_dir))
      if (!IsHidden(entry.path()) && entry.is_regular_file() && IsImageFile(entry.path()) &&
          !calibrated.count(entry.path().stem().string()))
        capture.warnings.push_back(Concat(entry.path().string(), ": no camera '",
                                          entry.path().stem().string(), "' in ",
                                          calibration_file.string(), ": plate ignored",
                                          did_you_mean(entry.path().stem().string())));
  if (fs::is_directory(masks_dir))
    for (const auto& entry : fs::directory_iterator(masks_dir)) {
      const std::string name = entry.path().filename().string();
      if (IsHidden(entry.path())) continue;
      if (calibrated.count(name)) RefuseBrokenLink(entry, name, "camera's masks");
      if (entry.is_directory() && !calibrated.count(name))
        capture.warnings.push_back(Concat(entry.path().string(), ": no camera '", name, "' in ",
                                          calibration_file.string(), ": masks ignored",
                                        did_you_mean(name)));
    }

  std::vector<SourceDetail> details;
  for (const Camera& camera : capture.calibration.cameras) {
    CameraSource source;
    SourceDetail detail;
    source.name = camera.name;
    const fs::path folder = cameras_dir / camera.name;
    const auto found = sources.find(camera.name);
    if (found == sources.end()) {
      // A file of the camera's name that is no video MeshCap reads (cam03.webm): named, as the
      // likely cause.
      std::string skipped;
      std::error_code ignored;
      for (const auto& entry : fs::directory_iterator(cameras_dir, ignored))
        if (entry.path().stem() == camera.name && !IsHidden(entry.path()) &&
            entry.is_regular_file(ignored))
          skipped += Concat(skipped.empty() ? "; " : ", ", entry.path().filename().string(),
                            " is not one of those");
      ThrowInvalid(cameras_dir.string(), ": camera '", camera.name,
                   "' is calibrated but has no frame folder or video (expected ",
                   folder.string(), "/ or ", folder.string(), ".mp4, .avi, .mkv or .mov",
                   skipped, ")");
    }
    if (fs::is_directory(found->second.front())) {
      source.kind = FrameSourceKind::kImageFolder;
      detail.frames = ListImages(folder, camera.name, "frame");
      source.frames = detail.frames.files;
      if (source.frames.empty())
        ThrowInvalid(folder.string(), ": camera '", camera.name, "': no PNG or JPEG frames");
      source.frame_count = static_cast<int>(source.frames.size());
      if (options.check_frame_sizes) CheckImageSize(source.frames.front(), camera, "frame 0");
    } else {
      source.kind = FrameSourceKind::kVideo;
      source.video = found->second.front();
      detail.video = VideoFrameCount(source.video, camera, options.check_frame_sizes,
                                     options.count_video_frames);
      source.frame_count = detail.video.frames;
      if (detail.video.off_rate >= 0) {
        source.video_seekable = false;
        const VideoCount& v = detail.video;
        const std::string file = source.video.filename().string();
        capture.warnings.push_back(Concat(
            source.video.string(), ": camera '", camera.name, "': variable frame rate: frame ",
            v.off_rate, " is at ", FormatSeconds(v.off_ms), " s where ", v.fps, " fps puts it at ",
            FormatSeconds(v.expected_ms), " s",
            v.declared != v.frames
                ? Concat(" (the container's ", v.declared, " frames are its duration at ", v.fps,
                         " fps; ", v.frames, " were decoded)")
                : std::string(),
            ". A frame's index is its position in the video, not its time; seeking cannot find "
            "frames by number, so a backward jump decodes again from the start (slow). For "
            "random access extract the frames into cameras/", camera.name,
            "/ in place of the video (ffmpeg -i ", file, " -fps_mode passthrough -start_number 0 ",
            camera.name, "/%06d.png)"));
      }
    }

    const std::vector<fs::path> plates =
        ImagesWithStem(backgrounds_dir, camera.name, "background plate");
    if (plates.size() > 1)
      ThrowInvalid(backgrounds_dir.string(), ": camera '", camera.name, "' has ", plates.size(),
                   " background plates: ", JoinPaths(plates), " (keep one)");
    if (!plates.empty()) source.background = plates.front();
    if (source.background && options.check_frame_sizes)
      CheckImageSize(*source.background, camera, "background plate");

    const fs::path mask_folder = masks_dir / camera.name;
    if (fs::is_directory(mask_folder)) {
      const ImageSequence masks = ListImages(mask_folder, camera.name, "mask");
      // Masks pair with frames by position: a mask missing where the frames have its number
      // shifts the later ones.
      CheckGaps({mask_folder, folder}, {camera.name, camera.name + "'s frames"},
                {&masks, &detail.frames}, "mask", &capture.warnings, 1);
      source.masks = masks.files;
      if (masks.files.size() != static_cast<size_t>(source.frame_count))
        ThrowInvalid(mask_folder.string(), ": camera '", camera.name, "' has ",
                     masks.files.size(), " masks for ", source.frame_count, " frames",
                     MaskCountDetail(masks, source, detail));
      if (options.check_frame_sizes) CheckImageSize(source.masks.front(), camera, "mask 0");
    }
    capture.cameras.push_back(std::move(source));
    details.push_back(std::move(detail));
  }

  {
    std::vector<fs::path> folders;
    std::vector<std::string> names;
    std::vector<const ImageSequence*> sequences;
    for (size_t i = 0; i < capture.cameras.size(); ++i) {
      folders.push_back(cameras_dir / capture.cameras[i].name);
      names.push_back(capture.cameras[i].name);
      sequences.push_back(&details[i].frames);
    }
    CheckGaps(folders, names, sequences, "frame", &capture.warnings);
  }

  // Frame counts must agree across cameras.
  int shortest = capture.cameras.front().frame_count, longest = shortest;
  for (const CameraSource& source : capture.cameras) {
    shortest = std::min(shortest, source.frame_count);
    longest = std::max(longest, source.frame_count);
  }
  if (shortest != longest) {
    std::string counts, ends;
    for (const CameraSource& source : capture.cameras)
      counts += Concat(counts.empty() ? "" : ", ", source.name, ": ", source.frame_count);
    for (size_t i = 0; i < capture.cameras.size(); ++i) {
      const CameraSource& source = capture.cameras[i];
      if (source.frame_count == longest) continue;
      ends += Concat(ends.empty() ? "" : "; ", LastFrameText(source, details[i]));
      // A shorter camera whose numbers start after a longer one's first frame, within its
      // numbering, lacks its first frames: trimming its end would shift it against the others.
      const ImageSequence& mine = details[i].frames;
      if (!mine.numbered()) continue;
      for (size_t j = 0; j < capture.cameras.size(); ++j) {
        const ImageSequence& other = details[j].frames;
        if (capture.cameras[j].frame_count != longest || !other.numbered()) continue;
        const long long first = mine.numbers.front();
        if (first <= other.numbers.front() || first > other.numbers.back()) continue;
        // Ending past the longer camera's end: its own counter, not missing first frames.
        if (mine.numbers.back() > other.numbers.back()) continue;
        const long long missing = first - other.numbers.front();
        ThrowInvalid(
            (cameras_dir / source.name).string(), ": camera '", source.name, "': ",
            missing == 1 ? "frame 0 (" : Concat("frames 0 to ", missing - 1, " ("),
            NameWithNumber(mine.names.front(), other.numbers.front()),
            missing == 1 ? ") is missing" : Concat(" to ", NameWithNumber(mine.names.front(),
                                                                         first - 1),
                                                    ") are missing"),
            ": ", source.name, " starts at ", mine.FirstName(), " but ", capture.cameras[j].name,
            " at ", other.FirstName(), " (trimming would shift ", source.name,
            " against the other cameras)");
      }
    }
    if (!options.trim)
      ThrowInvalid(cameras_dir.string(), ": cameras have different frame counts (", counts,
                   "): ", ends, "; trim to the shortest with --trim (Trim Cameras in Blender, "
                   "trim=True in Python)");
    capture.warnings.push_back(Concat("cameras have different frame counts (", counts, "): ",
                                      ends, "; trimmed to ", shortest));
    for (CameraSource& source : capture.cameras) {
      if (source.kind == FrameSourceKind::kImageFolder) source.frames.resize(shortest);
      if (!source.masks.empty()) source.masks.resize(shortest);
    }
  } else {
    // Every camera agrees, yet a video may have stopped short of what its container declares.
    for (size_t i = 0; i < capture.cameras.size(); ++i) {
      const std::string stopped = DecodingStopped(capture.cameras[i], details[i]);
      if (!stopped.empty()) capture.warnings.push_back(stopped);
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
