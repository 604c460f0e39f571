// Opening a camera's video through OpenCV's FFmpeg backend.
#pragma once

#include <filesystem>
#include <opencv2/videoio.hpp>

namespace meshcap {

// Opens `video` with OpenCV's FFmpeg backend; false when it does not open. Every video MeshCap
// reads goes through here, so that before the first one FFmpeg's own log is turned off
// (OPENCV_FFMPEG_LOGLEVEL=-8, unless the variable is already set): MeshCap names a video that
// does not open or decode itself, and FFmpeg's lines ("moov atom not found") would otherwise
// reach stderr beside that message. OpenCV reads the variable once, at its first FFmpeg open.
bool OpenVideo(cv::VideoCapture* reader, const std::filesystem::path& video);

}  // namespace meshcap
