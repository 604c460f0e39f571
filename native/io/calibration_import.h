// Importers for calibration files of other tools, to meshcap's Calibration (SPEC.md section 2).
//
//  - Pose2Sim / Anipose `.toml`: one table per camera with `name`, `size` = [w, h], `matrix`
//    (3x3 K), `distortions` = [k1, k2, p1, p2], `rotation` (Rodrigues vector of R) and
//    `translation` (t), both cam_from_world as in OpenCV; other tables (e.g. [metadata]) are
//    ignored. A table with `fisheye = true` is rejected (not the pinhole model).
//  - EasyMocap `intri.yml` + `extri.yml` (OpenCV FileStorage): `names`, `K_<name>`,
//    `dist_<name>`, and `Rot_<name>` (3x3) or `R_<name>` (Rodrigues 3x1, or 3x3), `T_<name>`.
//    The image size is `H_<name>` / `W_<name>` when present, else ImportOptions, else the first
//    image of `images/<name>/` (or video `videos/<name>.*`) next to the files.
//
// Both tools use OpenCV's conventions (x_cam = R X + t, pixel centres at integers), so values are
// copied as they are; only translations may be rescaled (Anipose boards are often in mm).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include "io/calibration.h"

namespace meshcap {

struct CalibrationImportOptions {
  // Frames per second written to the result (the formats above do not store it). Default 25.
  double fps = 25.0;
  // Multiplies every translation, e.g. 0.001 for millimetres to metres. Default 1.
  double translation_scale = 1.0;
  // Image size for EasyMocap cameras that do not store it, pixels; 0 = look for images.
  int width = 0;
  int height = 0;
  // Frames resized after calibrating: every camera's intrinsics are rescaled to this image size,
  // pixels (fx, cx by the width's ratio, fy, cy by the height's; the distortion is unchanged).
  // Refused for a camera whose aspect ratio it would change by more than a pixel. Applies to a
  // calibration.json too. 0 = keep each camera's size.
  int resize_width = 0;
  int resize_height = 0;
  // A capture folder: each camera whose frames there are of another size than it says is
  // rescaled to them, as resize does, the others left alone (one camera's frames resized is
  // no reason to rescale the rest). The folder is opened with its own calibration.json, its
  // cameras matched by name. Empty = none; not with resize.
  std::filesystem::path fit_frames;

  bool Check(std::string* error) const;
};

// A small TOML subset: tables ([name], [a.b] as the name "a.b"), key = value with bare or quoted
// keys, strings ("..." with \\ \" \n \t escapes, '...' literal), integers, floats, booleans and
// (nested, multi-line) arrays; # comments. Enough for calibration files, not a full TOML.
struct TomlValue {
  using Array = std::vector<TomlValue>;
  std::variant<bool, double, std::string, Array> value;
  int line = 0;  // where it was defined (for messages)

  bool IsNumber() const { return std::holds_alternative<double>(value); }
  bool IsString() const { return std::holds_alternative<std::string>(value); }
  bool IsBool() const { return std::holds_alternative<bool>(value); }
  bool IsArray() const { return std::holds_alternative<Array>(value); }
};
struct TomlTable {
  std::string name;
  int line = 0;
  std::vector<std::pair<std::string, TomlValue>> entries;  // in file order
  const TomlValue* Find(const std::string& key) const;
};
// Keys before the first table header go into a table named "". Throws std::invalid_argument
// "<source>:<line>: <problem>" on syntax errors and duplicate keys or tables.
std::vector<TomlTable> ParseToml(const std::string& text, const std::string& source);

// Pose2Sim / Anipose calibration. Throws std::invalid_argument naming the file, the camera
// (table) and the field.
Calibration ReadCalibrationToml(const std::filesystem::path& path,
                                const CalibrationImportOptions& options = {});
Calibration ParseCalibrationToml(const std::string& text, const std::string& source,
                                 const CalibrationImportOptions& options = {});

// EasyMocap intri.yml + extri.yml.
Calibration ReadCalibrationEasyMocap(const std::filesystem::path& intri,
                                     const std::filesystem::path& extri,
                                     const CalibrationImportOptions& options = {});

// `camera` with its intrinsics for the frames resized to width x height (OpenCV's convention:
// the top-left pixel's centre is (0, 0), so c' = (c + 0.5) s - 0.5). Throws std::invalid_argument
// naming `where` and the camera when the aspect ratio would change by more than a pixel.
void ResizeCamera(Camera* camera, int width, int height, const std::string& where);

// For an image of width x height where `camera` says otherwise: when it is a frame (`what`
// starts with "frame": frames resized after calibrating are common, a plate or mask alone is
// not) of the same aspect ratio, how to rescale the calibration to the frames; "" otherwise.
std::string ResizeHint(const std::string& what, int width, int height, const Camera& camera);

// CalibrationImportOptions::fit_frames on `calibration`: the names of the cameras rescaled.
std::vector<std::string> FitCamerasToFrames(Calibration* calibration,
                                            const std::filesystem::path& capture_root);

// Any supported calibration: calibration.json, a .toml file, intri.yml or extri.yml (or .yaml;
// the other one next to it), or a folder holding one of these (intri/extri first, then a .toml,
// calibration.json only when neither is there). A calibration.json is read as it is: options
// other than the defaults are named in its warnings. Throws std::invalid_argument naming the
// path when the format is not recognised.
Calibration ReadCalibrationAny(const std::filesystem::path& path,
                               const CalibrationImportOptions& options = {});

}  // namespace meshcap
