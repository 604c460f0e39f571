#include "io/calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "util/error.h"
#include "util/nearest_name.h"
#include "util/output_files.h"

namespace meshcap {

using nlohmann::json;

const Camera* Calibration::Find(const std::string& name) const {
  for (const Camera& camera : cameras)
    if (camera.name == name) return &camera;
  return nullptr;
}

namespace {

double Number(const json& value, const std::string& where) {
  if (!value.is_number()) ThrowInvalid(where, ": expected a number, got ", value.dump());
  const double number = value.get<double>();
  if (!std::isfinite(number)) ThrowInvalid(where, ": not a finite number");
  return number;
}

const json& Field(const json& object, const char* key, const std::string& where) {
  if (!object.is_object()) ThrowInvalid(where, ": expected an object");
  const auto it = object.find(key);
  if (it == object.end()) ThrowInvalid(where, ": missing field '", key, "'");
  return *it;
}

Eigen::MatrixXd Matrix(const json& value, int rows, int cols, const std::string& where) {
  const std::string shape = Concat(rows, "x", cols);
  if (!value.is_array() || static_cast<int>(value.size()) != rows)
    ThrowInvalid(where, ": expected a ", shape, " array (", rows, " rows)");
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const json& row = value[r];
    if (!row.is_array() || static_cast<int>(row.size()) != cols)
      ThrowInvalid(where, ": expected a ", shape, " array (row ", r, " has the wrong length)");
    for (int c = 0; c < cols; ++c) m(r, c) = Number(row[c], Concat(where, "[", r, "][", c, "]"));
  }
  return m;
}

Eigen::VectorXd Vector(const json& value, int min_size, int max_size, const std::string& where) {
  if (!value.is_array() || static_cast<int>(value.size()) < min_size ||
      static_cast<int>(value.size()) > max_size) {
    if (min_size == max_size) ThrowInvalid(where, ": expected an array of ", min_size, " numbers");
    ThrowInvalid(where, ": expected an array of ", min_size, " to ", max_size, " numbers");
  }
  Eigen::VectorXd v(value.size());
  for (size_t i = 0; i < value.size(); ++i) v[i] = Number(value[i], Concat(where, "[", i, "]"));
  return v;
}

// Fields SPEC.md section 2 defines, at the top level and per camera.
const std::vector<std::string> kTopLevelFields = {"format", "fps", "cameras"};
const std::vector<std::string> kCameraFields = {"name", "width", "height", "K", "dist", "R", "t"};

// One warning per field of `object` that is not in `known`, suggesting the closest known field
// that `object` lacks.
void WarnUnknownFields(const json& object, const std::vector<std::string>& known,
                       const std::string& where, std::vector<std::string>* warnings) {
  for (const auto& item : object.items()) {
    const std::string& key = item.key();
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::vector<std::string> missing;
    for (const std::string& field : known)
      if (!object.contains(field)) missing.push_back(field);
    const std::string guess = NearestName(key, missing);
    warnings->push_back(Concat(where, ": unknown field '", key, "' ignored",
                               guess.empty() ? "" : " (did you mean '", guess,
                               guess.empty() ? "" : "'?)"));
  }
}

int PositiveInt(const json& value, const std::string& where) {
  if (!value.is_number_integer() || value.get<long long>() <= 0 ||
      value.get<long long>() > 1000000)
    ThrowInvalid(where, ": expected a positive whole number of pixels, got ", value.dump());
  return value.get<int>();
}

}  // namespace

void CheckCamera(const Camera& camera, const std::string& where) {
  if (camera.width <= 0 || camera.height <= 0)
    ThrowInvalid(where, ": width and height must be positive");
  if (!camera.K.allFinite() || !camera.R.allFinite() || !camera.t.allFinite() ||
      !camera.dist.allFinite())
    ThrowInvalid(where, ": non-finite number in K, R, t or dist");
  if (camera.K(0, 0) <= 0 || camera.K(1, 1) <= 0)
    ThrowInvalid(where, ": field 'K': focal lengths K[0][0] and K[1][1] must be positive (got ",
                 camera.K(0, 0), ", ", camera.K(1, 1), ")");
  if (camera.K(1, 0) != 0 || camera.K(2, 0) != 0 || camera.K(2, 1) != 0 || camera.K(2, 2) != 1)
    ThrowInvalid(where, ": field 'K': expected an upper-triangular matrix with K[2] = [0, 0, 1]");
  const double orthogonality = (camera.R.transpose() * camera.R -
                                Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double determinant = camera.R.determinant();
  if (orthogonality > 1e-4 || std::abs(determinant - 1.0) > 1e-4)
    ThrowInvalid(where, ": field 'R': not a rotation matrix (|R^T R - I| = ", orthogonality,
                 ", det = ", determinant, ")");
}

Calibration ParseCalibrationJson(const std::string& text, const std::string& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // syntax errors and number overflow
    ThrowInvalid(source, ": not valid JSON: ", e.what());
  }
  if (!root.is_object()) ThrowInvalid(source, ": expected a JSON object at the top level");

  const json& format = Field(root, "format", source);
  if (!format.is_string() || format.get<std::string>() != kCalibrationFormat)
    ThrowInvalid(source, ": field 'format': expected \"", kCalibrationFormat, "\", got ",
                 format.dump());

  Calibration calibration;
  if (root.contains("fps")) {
    calibration.fps = Number(root["fps"], source + ": field 'fps'");
    if (calibration.fps <= 0) ThrowInvalid(source, ": field 'fps': must be positive");
  }
  WarnUnknownFields(root, kTopLevelFields, source, &calibration.warnings);
  const json& cameras = Field(root, "cameras", source);
  if (!cameras.is_array() || cameras.empty())
    ThrowInvalid(source, ": field 'cameras': expected a non-empty array");

  std::set<std::string> names;
  for (size_t index = 0; index < cameras.size(); ++index) {
    const json& entry = cameras[index];
    std::string where = Concat(source, ": camera ", index);
    const json& name = Field(entry, "name", where);
    if (!name.is_string() || name.get<std::string>().empty())
      ThrowInvalid(where, ": field 'name': expected a non-empty string");
    Camera camera;
    camera.name = name.get<std::string>();
    where = Concat(source, ": camera '", camera.name, "'");
    if (!names.insert(camera.name).second) ThrowInvalid(where, ": duplicate camera name");
    // The name is the camera's folder or video in cameras/, masks/ and the outputs.
    if (camera.name == "." || camera.name == ".." ||
        camera.name.find_first_of(std::string("/\\\0", 3)) != std::string::npos)
      ThrowInvalid(where, ": field 'name': not a file name (it names the camera's folder)");
    WarnUnknownFields(entry, kCameraFields, where, &calibration.warnings);

    camera.width = PositiveInt(Field(entry, "width", where), where + ": field 'width'");
    camera.height = PositiveInt(Field(entry, "height", where), where + ": field 'height'");
    camera.K = Matrix(Field(entry, "K", where), 3, 3, where + ": field 'K'");
    camera.R = Matrix(Field(entry, "R", where), 3, 3, where + ": field 'R'");
    camera.t = Vector(Field(entry, "t", where), 3, 3, where + ": field 't'");
    if (entry.contains("dist")) {
      const Eigen::VectorXd dist = Vector(entry["dist"], 0, 5, where + ": field 'dist'");
      camera.dist.head(dist.size()) = dist;
    }
    CheckCamera(camera, where);
    calibration.cameras.push_back(std::move(camera));
  }
  return calibration;
}

Calibration ReadCalibrationJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInvalid(path.string(), ": cannot open the calibration file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseCalibrationJson(text.str(), path.string());
}

void WriteCalibrationJson(const Calibration& calibration, const std::filesystem::path& path) {
  json root;
  root["format"] = kCalibrationFormat;
  root["fps"] = calibration.fps;
  root["cameras"] = json::array();
  for (const Camera& camera : calibration.cameras) {
    json entry;
    entry["name"] = camera.name;
    entry["width"] = camera.width;
    entry["height"] = camera.height;
    auto rows = [](const Eigen::Matrix3d& m) {
      json out = json::array();
      for (int r = 0; r < 3; ++r) out.push_back({m(r, 0), m(r, 1), m(r, 2)});
      return out;
    };
    entry["K"] = rows(camera.K);
    entry["dist"] = {camera.dist[0], camera.dist[1], camera.dist[2], camera.dist[3],
                     camera.dist[4]};
    entry["R"] = rows(camera.R);
    entry["t"] = {camera.t[0], camera.t[1], camera.t[2]};
    root["cameras"].push_back(entry);
  }
  WriteFileAtomically(path, root.dump(2) + "\n");
}

}  // namespace meshcap
