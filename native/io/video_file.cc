#include "io/video_file.h"

#include <cmath>
#include <cstdlib>
#include <string>

extern "C" {
#include <libavformat/avformat.h>
}

namespace meshcap {

namespace fs = std::filesystem;

void QuietFFmpegLog() {
  // Once (a static's initialisation is thread-safe). -8 is AV_LOG_QUIET.
  static const bool quiet = std::getenv("OPENCV_FFMPEG_LOGLEVEL") || std::getenv("OPENCV_FFMPEG_DEBUG") ||
                            setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", /*overwrite=*/0) == 0;
  (void)quiet;
}

bool OpenVideo(cv::VideoCapture* reader, const fs::path& video) {
  QuietFFmpegLog();
  return reader->open(video.string(), cv::CAP_FFMPEG) && reader->isOpened();
}

std::optional<int> DeclaredFramesFromStart(const fs::path& video, double fps) {
  if (!(fps > 0)) return std::nullopt;
  // The log level OpenCV set at its first open holds for these calls too (it is FFmpeg's
  // global): hence after OpenVideo.
  AVFormatContext* format = nullptr;
  if (avformat_open_input(&format, video.c_str(), nullptr, nullptr) < 0) return std::nullopt;
  // Matroska measures its duration from time 0 (as FFmpeg writes and reads it); others from
  // the stream's start.
  if (!format->iformat || std::string(format->iformat->name).rfind("matroska", 0) != 0) {
    avformat_close_input(&format);
    return std::nullopt;
  }
  // The stream OpenCV decodes: the first video stream.
  auto first_video = [format]() -> const AVStream* {
    for (unsigned i = 0; i < format->nb_streams; ++i)
      if (format->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_VIDEO) return format->streams[i];
    return nullptr;
  };
  std::optional<int> count;
  // A count in the header (MP4, MOV, AVI) settles it without probing the stream (6 ms).
  const AVStream* listed = first_video();
  if ((!listed || listed->nb_frames == 0) && avformat_find_stream_info(format, nullptr) >= 0) {
    const AVStream* stream = first_video();
    if (stream && stream->nb_frames == 0 && stream->start_time != AV_NOPTS_VALUE &&
        stream->start_time > 0) {
      // OpenCV's duration: the container's, else the stream's.
      double seconds = static_cast<double>(format->duration) / AV_TIME_BASE;
      if (format->duration == AV_NOPTS_VALUE || seconds < 0.000025)
        seconds = static_cast<double>(stream->duration) * av_q2d(stream->time_base);
      const double start = static_cast<double>(stream->start_time) * av_q2d(stream->time_base);
      // Rounded as OpenCV rounds its count.
      if (seconds > start) count = static_cast<int>(std::floor((seconds - start) * fps + 0.5));
    }
  }
  avformat_close_input(&format);
  return count;
}

}  // namespace meshcap
