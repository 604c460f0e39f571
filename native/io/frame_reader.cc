#include "io/frame_reader.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "io/calibration_import.h"
#include "io/jpeg_data.h"
#include "io/video_file.h"
#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

bool FrameReaderOptions::Check(std::string* error) const {
  if (max_forward_decode < 0) {
    if (error) *error = "FrameReaderOptions.max_forward_decode must be >= 0";
    return false;
  }
  return true;
}

namespace {

bool EndsWithJpegEoi(const std::vector<uchar>& bytes) {
  // Some encoders pad after EOI: look for FF D9 in the last 64 bytes.
  const size_t n = bytes.size();
  const size_t stop = n > 64 ? n - 64 : 0;
  for (size_t i = n - 1; i > stop; --i)
    if (bytes[i - 1] == 0xFF && bytes[i] == 0xD9) return true;
  return false;
}

bool HasPngIend(const std::vector<uchar>& bytes) {
  static const uchar kIend[] = {'I', 'E', 'N', 'D'};
  if (bytes.size() < 12) return false;
  const size_t from = bytes.size() >= 64 ? bytes.size() - 64 : 0;
  return std::search(bytes.begin() + from, bytes.end(), std::begin(kIend), std::end(kIend)) !=
         bytes.end();
}

}  // namespace

cv::Mat DecodeImageFile(const fs::path& path, int flags, std::string* problem) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *problem = "cannot open the file";
    return {};
  }
  std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) {
    *problem = "empty file (truncated image)";
    return {};
  }
  const bool jpeg = bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF;
  const bool png = bytes.size() >= 8 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' &&
                   bytes[3] == 'G';
  if ((jpeg && !EndsWithJpegEoi(bytes)) || (png && !HasPngIend(bytes))) {
    *problem = jpeg ? "truncated JPEG (no end-of-image marker)" : "truncated PNG (no IEND chunk)";
    return {};
  }
  if (jpeg && !JpegDataIsWhole(bytes, problem)) return {};
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, flags);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) *problem = "cannot decode (unreadable or truncated image)";
  return image;
}

struct FrameReader::VideoState {
  std::mutex mutex;
  cv::VideoCapture reader;
  int next = 0;  // index of the frame the next read() returns
  std::atomic<long long> seeks = 0;
};

FrameReader::FrameReader(const Capture& capture, FrameReaderOptions options)
    : capture_(capture), options_(options) {
  std::string error;
  if (!options_.Check(&error)) ThrowInvalid(error);
  if (capture_.cameras.size() != capture_.calibration.cameras.size())
    ThrowInvalid(capture_.root.string(), ": capture lists ", capture_.cameras.size(),
                 " camera sources for ", capture_.calibration.cameras.size(),
                 " calibrated cameras");
  videos_.resize(capture_.cameras.size());
  for (size_t i = 0; i < capture_.cameras.size(); ++i)
    if (capture_.cameras[i].kind == FrameSourceKind::kVideo)
      videos_[i] = std::make_unique<VideoState>();
}

FrameReader::~FrameReader() = default;

void FrameReader::CheckIndex(int camera, int frame, const char* what) const {
  if (camera < 0 || camera >= camera_count())
    ThrowInvalid(capture_.root.string(), ": camera index ", camera, " out of range (",
                 camera_count(), " cameras)");
  if (frame < 0 || frame >= capture_.frame_count)
    ThrowInvalid(capture_.root.string(), ": camera '", capture_.cameras[camera].name, "': ",
                 what, " ", frame, " out of range (", capture_.frame_count, " frames)");
}

bool FrameReader::Lookup(const Key& key, cv::Mat* image) {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  const auto it = cache_.find(key);
  if (it == cache_.end()) return false;
  lru_.splice(lru_.begin(), lru_, it->second.position);
  *image = it->second.image;
  return true;
}

void FrameReader::Insert(const Key& key, const cv::Mat& image) {
  const size_t bytes = image.total() * image.elemSize();
  if (bytes > options_.cache_bytes) return;
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (cache_.count(key)) return;  // another thread decoded it meanwhile
  while (cached_bytes_ + bytes > options_.cache_bytes && !lru_.empty()) {
    const Key oldest = lru_.back();
    const auto it = cache_.find(oldest);
    cached_bytes_ -= it->second.image.total() * it->second.image.elemSize();
    cache_.erase(it);
    lru_.pop_back();
  }
  lru_.push_front(key);
  cache_.emplace(key, Entry{image, lru_.begin()});
  cached_bytes_ += bytes;
}

size_t FrameReader::cached_bytes() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cached_bytes_;
}

long long FrameReader::video_seeks() const {
  long long total = 0;
  for (const auto& video : videos_)
    if (video) total += video->seeks;
  return total;
}

cv::Mat FrameReader::ReadImage(const fs::path& path, int camera, int frame, const char* what,
                               bool as_mask) {
  const Camera& calibrated = capture_.calibration.cameras[camera];
  const std::string where = Concat(path.string(), ": camera '", calibrated.name, "': ", what,
                                   frame >= 0 ? Concat(" ", frame) : std::string());
  std::string problem;
  // Masks keep their bit depth and channels (a 16-bit mask of 0/1 would read as all 0 through
  // an 8-bit conversion, which keeps the high byte); alpha is dropped (IMREAD_ANYCOLOR).
  const int flags = as_mask ? cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR : cv::IMREAD_COLOR;
  cv::Mat image = DecodeImageFile(path, flags, &problem);
  if (image.empty()) ThrowInvalid(where, ": ", problem);
  if (image.cols != calibrated.width || image.rows != calibrated.height)
    ThrowInvalid(where, " is ", image.cols, "x", image.rows, " but calibration.json says ",
                 calibrated.width, "x", calibrated.height,
                 ResizeHint(what, image.cols, image.rows, calibrated));
  return image;
}

cv::Mat FrameReader::ReadVideoFrame(int camera, int frame) {
  VideoState& video = *videos_[camera];
  const CameraSource& source = capture_.cameras[camera];
  const Camera& calibrated = capture_.calibration.cameras[camera];
  const std::string where =
      Concat(source.video.string(), ": camera '", source.name, "': frame ", frame);
  std::lock_guard<std::mutex> lock(video.mutex);
  auto open_at_start = [&] {
    if (!OpenVideo(&video.reader, source.video))
      ThrowInvalid(source.video.string(), ": camera '", source.name, "': cannot open the video");
    video.next = 0;
  };
  if (!video.reader.isOpened()) open_at_start();
  cv::Mat image;
  // Frames decoded on the way to the requested one are cached too: the next request is likely
  // to be one of them (a tracker walks forward in time).
  // A video whose timestamps stray from its rate cannot seek by frame number (it would land on
  // another frame): it decodes forward, from a reopened start for a backward jump.
  const bool decode_through =
      frame >= video.next &&
      (!source.video_seekable || frame - video.next <= options_.max_forward_decode);
  if (!decode_through && !source.video_seekable) {
    video.reader.release();
    open_at_start();
    ++video.seeks;
  } else if (!decode_through) {
    // Backward, the frames just before are likely next (the tracker's backward sweep), and each
    // seek decodes from the keyframe anyway: land a few frames early and cache them, as many
    // as leave room for every camera's.
    int behind = 0;
    if (frame < video.next) {
      const size_t frame_bytes = size_t{3} * calibrated.width * calibrated.height;
      const size_t per_camera = options_.cache_bytes / frame_bytes / camera_count();
      behind = static_cast<int>(std::min<size_t>(per_camera / 2, options_.max_forward_decode));
    }
    const int start = std::max(0, frame - behind);
    video.reader.set(cv::CAP_PROP_POS_FRAMES, start);
    ++video.seeks;
    video.next = start;
  }
  while (video.next <= frame) {
    cv::Mat decoded;
    if (!video.reader.read(decoded) || decoded.empty()) {
      video.reader.release();  // reopen on the next request
      ThrowInvalid(Concat(source.video.string(), ": camera '", source.name, "': frame ",
                          video.next),
                   ": cannot decode (the video ends early or is corrupt; the capture expects ",
                   capture_.frame_count, " frames)");
    }
    if (decoded.type() != CV_8UC3) {
      cv::Mat converted;
      if (decoded.channels() == 1) cv::cvtColor(decoded, converted, cv::COLOR_GRAY2BGR);
      else if (decoded.channels() == 4) cv::cvtColor(decoded, converted, cv::COLOR_BGRA2BGR);
      else decoded.convertTo(converted, CV_8U);
      decoded = converted;
    }
    if (decoded.cols != calibrated.width || decoded.rows != calibrated.height)
      ThrowInvalid(where, " is ", decoded.cols, "x", decoded.rows, " but calibration.json says ",
                   calibrated.width, "x", calibrated.height,
                   ResizeHint("frame", decoded.cols, decoded.rows, calibrated));
    if (video.next == frame) image = decoded;
    else Insert({static_cast<int>(Kind::kFrame), camera, video.next}, decoded);
    ++video.next;
  }
  return image;
}

cv::Mat FrameReader::Frame(int camera, int frame) {
  CheckIndex(camera, frame, "frame");
  const Key key{static_cast<int>(Kind::kFrame), camera, frame};
  cv::Mat image;
  if (Lookup(key, &image)) return image;
  const CameraSource& source = capture_.cameras[camera];
  if (source.kind == FrameSourceKind::kVideo) {
    image = ReadVideoFrame(camera, frame);
  } else {
    image = ReadImage(source.frames[frame], camera, frame, "frame", /*as_mask=*/false);
  }
  Insert(key, image);
  return image;
}

bool FrameReader::HasBackground(int camera) const {
  CheckIndex(camera, 0, "frame");
  return capture_.cameras[camera].background.has_value();
}

bool FrameReader::HasMasks(int camera) const {
  CheckIndex(camera, 0, "frame");
  return !capture_.cameras[camera].masks.empty();
}

cv::Mat FrameReader::Background(int camera) {
  if (!HasBackground(camera)) return {};
  const Key key{static_cast<int>(Kind::kBackground), camera, 0};
  cv::Mat image;
  if (Lookup(key, &image)) return image;
  image = ReadImage(*capture_.cameras[camera].background, camera, -1, "background plate",
                    /*as_mask=*/false);
  Insert(key, image);
  return image;
}

cv::Mat FrameReader::Mask(int camera, int frame) {
  CheckIndex(camera, frame, "mask");
  if (!HasMasks(camera)) return {};
  const Key key{static_cast<int>(Kind::kMask), camera, frame};
  cv::Mat image;
  if (Lookup(key, &image)) return image;
  const CameraSource& source = capture_.cameras[camera];
  if (frame >= static_cast<int>(source.masks.size()))
    ThrowInvalid(capture_.root.string(), ": camera '", source.name, "': mask ", frame,
                 " missing (", source.masks.size(), " masks)");
  const cv::Mat stored = ReadImage(source.masks[frame], camera, frame, "mask", /*as_mask=*/true);
  // Any non-zero value, in any colour channel and at any depth, is subject.
  std::vector<cv::Mat> channels;
  cv::split(stored, channels);
  image = cv::Mat::zeros(stored.size(), CV_8U);
  for (const cv::Mat& channel : channels) image |= channel != 0;
  Insert(key, image);
  return image;
}

}  // namespace meshcap
