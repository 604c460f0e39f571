// Opening a camera's video through OpenCV's FFmpeg backend, and what its container says that
// OpenCV does not pass on.
#pragma once

#include <filesystem>
#include <opencv2/videoio.hpp>
#include <optional>

namespace meshcap {

// Turns FFmpeg's own log off for the videos OpenCV opens from now on (OPENCV_FFMPEG_LOGLEVEL=-8),
// unless the user set that variable or OPENCV_FFMPEG_DEBUG: MeshCap names a video that does not
// open or decode itself, and FFmpeg's lines ("moov atom not found") would otherwise reach stderr
// beside that message. OpenCV reads the variable once, at its first FFmpeg open. It changes the
// environment: the CLI's main and the Python module's import call it before any worker thread;
// OpenVideo calls it again for other users of the library (once, a no-op after that).
void QuietFFmpegLog();

// Opens `video` with OpenCV's FFmpeg backend; false when it does not open. Every video MeshCap
// reads goes through here (QuietFFmpegLog first).
bool OpenVideo(cv::VideoCapture* reader, const std::filesystem::path& video);

// OpenCV's declared frame count (CAP_PROP_FRAME_COUNT) counted from the video stream's first
// timestamp, not from time 0, for Matroska/WebM; nullopt for other containers (a fragmented MP4's
// duration already runs from its start), when the stream starts at 0, or it cannot be probed. Without a stored count OpenCV takes the duration at `fps`, and
// Matroska's (as FFmpeg writes and reads it) runs from time 0: a complete video that starts at
// 1 s would declare a second of frames it lacks, as if cut short. Call after OpenVideo.
std::optional<int> DeclaredFramesFromStart(const std::filesystem::path& video, double fps);

}  // namespace meshcap
