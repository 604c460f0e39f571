#include "io/video_file.h"

#include <cstdlib>

namespace meshcap {

namespace fs = std::filesystem;

bool OpenVideo(cv::VideoCapture* reader, const fs::path& video) {
  // Once, before the first open (a static's initialisation is thread-safe). -8 is AV_LOG_QUIET;
  // a value the user set is kept, so FFmpeg's messages can be had back.
  static const bool quiet = setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", /*overwrite=*/0) == 0;
  (void)quiet;
  return reader->open(video.string(), cv::CAP_FFMPEG) && reader->isOpened();
}

}  // namespace meshcap
