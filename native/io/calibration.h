// Multi-camera calibration: SPEC.md section 2 (calibration.json, "meshcap.calibration.v1").
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "camera/camera.h"

namespace meshcap {

inline constexpr char kCalibrationFormat[] = "meshcap.calibration.v1";

struct Calibration {
  double fps = 25.0;  // frames per second of the capture
  std::vector<Camera> cameras;
  // What reading the file noticed but accepted: fields SPEC.md does not define (a misspelled
  // optional "dsit" or "fsp" would otherwise leave its default silently), naming file, camera
  // and field.
  std::vector<std::string> warnings;

  // nullptr when no camera has that name.
  const Camera* Find(const std::string& name) const;
};

// Reads calibration.json. Throws std::invalid_argument naming the file, the camera and the field
// for a missing key, a wrong shape, a non-finite number, an R that is not a rotation, a
// non-positive focal length, duplicate names or bad image sizes. Unknown fields are accepted
// and listed in `warnings`.
Calibration ReadCalibrationJson(const std::filesystem::path& path);
// The same from text; `source` names the origin in error messages.
Calibration ParseCalibrationJson(const std::string& text, const std::string& source);

// Complete or not at all (util/output_files.h): on failure the previous file stays.
void WriteCalibrationJson(const Calibration& calibration, const std::filesystem::path& path);

// Checks one camera's values; `where` prefixes the message (e.g. "calib.json: camera 'cam00'").
void CheckCamera(const Camera& camera, const std::string& where);

}  // namespace meshcap
