#include "io/calibration_import.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "io/video_file.h"
#include "util/error.h"

namespace meshcap {

namespace fs = std::filesystem;

bool CalibrationImportOptions::Check(std::string* error) const {
  auto fail = [&](const char* message) {
    if (error) *error = std::string("CalibrationImportOptions.") + message;
    return false;
  };
  if (!(fps > 0 && std::isfinite(fps))) return fail("fps must be positive");
  if (!(translation_scale > 0 && std::isfinite(translation_scale)))
    return fail("translation_scale must be positive");
  if (width < 0 || height < 0 || (width == 0) != (height == 0))
    return fail("width and height must both be positive, or both 0");
  if (resize_width < 0 || resize_height < 0 || (resize_width == 0) != (resize_height == 0))
    return fail("resize_width and resize_height must both be positive, or both 0");
  if (resize_width > 0 && !fit_frames.empty())
    return fail("fit_frames and resize_width exclude each other (one rescales every camera, the "
                "other each to its frames)");
  return true;
}

const TomlValue* TomlTable::Find(const std::string& key) const {
  for (const auto& [name, value] : entries)
    if (name == key) return &value;
  return nullptr;
}

// ------------------------------------------------------------------------------------------------
// TOML subset parser: a cursor over the whole text (arrays may span lines).

namespace {

class TomlParser {
 public:
  TomlParser(const std::string& text, const std::string& source) : s_(text), source_(source) {}

  std::vector<TomlTable> Parse() {
    std::vector<TomlTable> tables(1);
    tables[0].line = 1;
    std::set<std::string> table_names;
    while (true) {
      SkipBlank(/*newlines=*/true);
      if (AtEnd()) break;
      if (s_[pos_] == '[') {
        ++pos_;
        if (Peek() == '[') Fail("arrays of tables ([[...]]) are not supported");
        SkipBlank(false);
        std::string name = Key();
        while (Peek() == '.') {
          ++pos_;
          name += "." + Key();
        }
        SkipBlank(false);
        Expect(']');
        EndOfLine();
        if (!table_names.insert(name).second) Fail("duplicate table [", name, "]");
        tables.push_back({name, line_, {}});
        continue;
      }
      const int key_line = line_;
      std::string key = Key();
      SkipBlank(false);
      Expect('=');
      SkipBlank(false);
      TomlTable& table = tables.back();
      if (table.Find(key))
        Fail("duplicate key '", key, "'", table.name.empty() ? "" : " in [" + table.name + "]");
      TomlValue value = Value();
      value.line = key_line;
      EndOfLine();
      table.entries.emplace_back(std::move(key), std::move(value));
    }
    if (tables.front().entries.empty()) tables.erase(tables.begin());
    return tables;
  }

 private:
  template <typename... Parts>
  [[noreturn]] void Fail(Parts&&... parts) const {
    ThrowInvalid(source_, ":", line_, ": ", std::forward<Parts>(parts)...);
  }
  bool AtEnd() const { return pos_ >= s_.size(); }
  char Peek() const { return AtEnd() ? '\0' : s_[pos_]; }
  void Expect(char c) {
    if (Peek() != c) Fail("expected '", c, "'", AtEnd() ? " before the end of the file" : "");
    ++pos_;
  }
  // Skips spaces, tabs and comments; with `newlines` also line breaks.
  void SkipBlank(bool newlines) {
    while (!AtEnd()) {
      const char c = s_[pos_];
      if (c == ' ' || c == '\t' || c == '\r') {
        ++pos_;
      } else if (c == '#') {
        while (!AtEnd() && s_[pos_] != '\n') ++pos_;
      } else if (c == '\n' && newlines) {
        ++pos_;
        ++line_;
      } else {
        break;
      }
    }
  }
  void EndOfLine() {
    SkipBlank(false);
    if (AtEnd()) return;
    if (s_[pos_] != '\n') Fail("unexpected '", s_[pos_], "' after the value");
    ++pos_;
    ++line_;
  }
  std::string Key() {
    if (Peek() == '"' || Peek() == '\'') return String();
    const size_t start = pos_;
    while (!AtEnd() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_' ||
                        s_[pos_] == '-'))
      ++pos_;
    if (pos_ == start) Fail("expected a key");
    return s_.substr(start, pos_ - start);
  }
  std::string String() {
    const char quote = s_[pos_++];
    std::string out;
    while (true) {
      if (AtEnd() || s_[pos_] == '\n') Fail("unterminated string");
      const char c = s_[pos_++];
      if (c == quote) break;
      if (c == '\\' && quote == '"') {
        if (AtEnd()) Fail("unterminated string");
        const char e = s_[pos_++];
        switch (e) {
          case 'n': out += '\n'; break;
          case 't': out += '\t'; break;
          case '\\': out += '\\'; break;
          case '"': out += '"'; break;
          default: Fail("unsupported escape '\\", e, "'");
        }
      } else {
        out += c;
      }
    }
    return out;
  }
  TomlValue Value() {
    TomlValue v;
    const char c = Peek();
    if (c == '"' || c == '\'') {
      v.value = String();
    } else if (c == '[') {
      ++pos_;
      TomlValue::Array items;
      while (true) {
        SkipBlank(true);
        if (Peek() == ']') {
          ++pos_;
          break;
        }
        items.push_back(Value());
        SkipBlank(true);
        if (Peek() == ',') {
          ++pos_;
        } else if (Peek() != ']') {
          Fail("expected ',' or ']' in an array");
        }
      }
      v.value = std::move(items);
    } else if (c == '{') {
      Fail("inline tables are not supported");
    } else {
      const size_t start = pos_;
      while (!AtEnd() && !std::strchr(" \t\r\n,]#", s_[pos_])) ++pos_;
      std::string token = s_.substr(start, pos_ - start);
      if (token == "true" || token == "false") {
        v.value = token == "true";
      } else {
        token.erase(std::remove(token.begin(), token.end(), '_'), token.end());
        char* end = nullptr;
        const double number = std::strtod(token.c_str(), &end);
        if (token.empty() || end != token.c_str() + token.size() || token == "nan" ||
            token == "inf" || token == "+inf" || token == "-inf")
          Fail("expected a value, got '", s_.substr(start, pos_ - start), "'");
        v.value = number;
      }
    }
    return v;
  }

  const std::string& s_;
  std::string source_;
  size_t pos_ = 0;
  int line_ = 1;
};

std::string ReadText(const fs::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalid(path.string(), ": cannot open the ", what);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// --- TOML fields ---

std::vector<double> NumberList(const TomlValue& value, size_t min_size, size_t max_size,
                               const std::string& where) {
  const auto* array = std::get_if<TomlValue::Array>(&value.value);
  if (!array || array->size() < min_size || array->size() > max_size) {
    if (min_size == max_size)
      ThrowInvalid(where, ": expected an array of ", min_size, " numbers");
    ThrowInvalid(where, ": expected an array of ", min_size, " to ", max_size, " numbers");
  }
  std::vector<double> out;
  for (size_t i = 0; i < array->size(); ++i) {
    const auto* number = std::get_if<double>(&(*array)[i].value);
    if (!number) ThrowInvalid(where, "[", i, "]: expected a number");
    if (!std::isfinite(*number)) ThrowInvalid(where, "[", i, "]: not a finite number");
    out.push_back(*number);
  }
  return out;
}

const TomlValue& Required(const TomlTable& table, const char* key, const std::string& where) {
  const TomlValue* value = table.Find(key);
  if (!value) ThrowInvalid(where, ": missing field '", key, "'");
  return *value;
}

Eigen::Matrix3d RodriguesToMatrix(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

}  // namespace

std::vector<TomlTable> ParseToml(const std::string& text, const std::string& source) {
  return TomlParser(text, source).Parse();
}

Calibration ParseCalibrationToml(const std::string& text, const std::string& source,
                                 const CalibrationImportOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(error);
  const std::vector<TomlTable> tables = ParseToml(text, source);
  Calibration calibration;
  calibration.fps = options.fps;
  std::set<std::string> names;
  for (const TomlTable& table : tables) {
    if (!table.Find("matrix")) continue;  // [metadata] and the like
    std::string where = Concat(source, ": camera [", table.name, "]");
    Camera camera;
    camera.name = table.name;
    if (const TomlValue* name = table.Find("name")) {
      if (!name->IsString() || std::get<std::string>(name->value).empty())
        ThrowInvalid(where, ": field 'name': expected a non-empty string");
      camera.name = std::get<std::string>(name->value);
    }
    where = Concat(source, ": camera '", camera.name, "'");
    if (!names.insert(camera.name).second) ThrowInvalid(where, ": duplicate camera name");
    if (const TomlValue* fisheye = table.Find("fisheye");
        fisheye && fisheye->IsBool() && std::get<bool>(fisheye->value))
      ThrowInvalid(where, ": field 'fisheye': fisheye cameras are not supported (pinhole model "
                          "with OpenCV distortion only)");

    const auto size = NumberList(Required(table, "size", where), 2, 2, where + ": field 'size'");
    for (double v : size)
      if (v <= 0 || v != std::floor(v) || v > 1e6)
        ThrowInvalid(where, ": field 'size': expected [width, height] in whole pixels, got [",
                     size[0], ", ", size[1], "]");
    camera.width = static_cast<int>(size[0]);
    camera.height = static_cast<int>(size[1]);

    const TomlValue& matrix = Required(table, "matrix", where);
    const auto* rows = std::get_if<TomlValue::Array>(&matrix.value);
    if (!rows || rows->size() != 3)
      ThrowInvalid(where, ": field 'matrix': expected a 3x3 array (3 rows)");
    for (int r = 0; r < 3; ++r) {
      const auto row = NumberList((*rows)[r], 3, 3, Concat(where, ": field 'matrix' row ", r));
      for (int c = 0; c < 3; ++c) camera.K(r, c) = row[c];
    }
    if (const TomlValue* dist = table.Find("distortions")) {
      const auto d = NumberList(*dist, 0, 5, where + ": field 'distortions'");
      for (size_t i = 0; i < d.size(); ++i) camera.dist[i] = d[i];
    }
    const auto rotation =
        NumberList(Required(table, "rotation", where), 3, 3, where + ": field 'rotation'");
    camera.R = RodriguesToMatrix({rotation[0], rotation[1], rotation[2]});
    const auto translation = NumberList(Required(table, "translation", where), 3, 3,
                                        where + ": field 'translation'");
    camera.t = Eigen::Vector3d(translation[0], translation[1], translation[2]) *
               options.translation_scale;
    CheckCamera(camera, where);
    calibration.cameras.push_back(std::move(camera));
  }
  if (calibration.cameras.empty())
    ThrowInvalid(source, ": no camera tables (a table with 'matrix', 'size', 'rotation', "
                         "'translation')");
  return calibration;
}

Calibration ReadCalibrationToml(const fs::path& path, const CalibrationImportOptions& options) {
  return ParseCalibrationToml(ReadText(path, "calibration file"), path.string(), options);
}

// ------------------------------------------------------------------------------------------------
// EasyMocap (OpenCV FileStorage YAML).

namespace {

cv::FileStorage OpenStorage(const fs::path& path) {
  if (!fs::is_regular_file(path)) ThrowInvalid(path.string(), ": missing");
  cv::FileStorage storage;
  try {
    storage.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    ThrowInvalid(path.string(), ": not a readable OpenCV YAML/XML file: ", e.err);
  }
  if (!storage.isOpened())
    ThrowInvalid(path.string(), ": not a readable OpenCV YAML/XML file");
  return storage;
}

std::vector<std::string> Names(const cv::FileStorage& storage, const fs::path& path) {
  const cv::FileNode node = storage["names"];
  if (node.empty() || !node.isSeq())
    ThrowInvalid(path.string(), ": missing field 'names' (a list of camera names)");
  std::vector<std::string> names;
  for (const cv::FileNode& item : node) {
    std::string name;
    if (item.isString()) name = item.string();
    else if (item.isInt()) name = std::to_string(static_cast<int>(item));
    if (name.empty()) ThrowInvalid(path.string(), ": field 'names': expected strings");
    names.push_back(name);
  }
  if (names.empty()) ThrowInvalid(path.string(), ": field 'names' is empty");
  return names;
}

cv::Mat MatrixField(const cv::FileStorage& storage, const std::string& key,
                    const std::string& where, bool required = true) {
  const cv::FileNode node = storage[key];
  if (node.empty()) {
    if (required) ThrowInvalid(where, ": missing field '", key, "'");
    return {};
  }
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) ThrowInvalid(where, ": field '", key, "': expected an !!opencv-matrix");
  m.convertTo(m, CV_64F);
  if (!cv::checkRange(m))
    ThrowInvalid(where, ": field '", key, "': not a finite number (NaN or inf)");
  return m;
}

cv::Size ImageSizeNextTo(const fs::path& folder, const std::string& name) {
  const fs::path images = folder / "images" / name;
  if (fs::is_directory(images)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(images))
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    if (!files.empty()) {
      const cv::Mat first = cv::imread(std::min_element(files.begin(), files.end())->string());
      if (!first.empty()) return first.size();
    }
  }
  const fs::path videos = folder / "videos";
  if (fs::is_directory(videos)) {
    for (const auto& entry : fs::directory_iterator(videos)) {
      if (entry.path().stem() != name || !IsVideoFile(entry.path())) continue;
      cv::VideoCapture reader;
      cv::Mat first;
      if (OpenVideo(&reader, entry.path()) && reader.read(first) && !first.empty())
        return first.size();
    }
  }
  return {};
}

}  // namespace

Calibration ReadCalibrationEasyMocap(const fs::path& intri_path, const fs::path& extri_path,
                                     const CalibrationImportOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(error);
  const cv::FileStorage intri = OpenStorage(intri_path);
  const cv::FileStorage extri = OpenStorage(extri_path);
  const std::vector<std::string> names = Names(intri, intri_path);
  const std::vector<std::string> extri_names = Names(extri, extri_path);
  for (const std::string& name : names)
    if (std::find(extri_names.begin(), extri_names.end(), name) == extri_names.end())
      ThrowInvalid(extri_path.string(), ": camera '", name, "' is in ", intri_path.string(),
                   " but not in 'names' here");

  Calibration calibration;
  calibration.fps = options.fps;
  std::set<std::string> seen;
  for (const std::string& name : names) {
    const std::string in_where = Concat(intri_path.string(), ": camera '", name, "'");
    const std::string ex_where = Concat(extri_path.string(), ": camera '", name, "'");
    if (!seen.insert(name).second) ThrowInvalid(in_where, ": duplicate camera name");
    Camera camera;
    camera.name = name;
    const cv::Mat K = MatrixField(intri, "K_" + name, in_where);
    if (K.rows != 3 || K.cols != 3)
      ThrowInvalid(in_where, ": field 'K_", name, "': expected 3x3, got ", K.rows, "x", K.cols);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) camera.K(r, c) = K.at<double>(r, c);
    const cv::Mat dist = MatrixField(intri, "dist_" + name, in_where, /*required=*/false);
    if (!dist.empty()) {
      if (dist.total() > 5 || (dist.rows != 1 && dist.cols != 1))
        ThrowInvalid(in_where, ": field 'dist_", name, "': expected 1xN with N <= 5, got ",
                     dist.rows, "x", dist.cols);
      for (size_t i = 0; i < dist.total(); ++i) camera.dist[i] = dist.at<double>(int(i));
    }

    // Image size: stored, given, or from the images next to the files.
    const cv::FileNode h = intri["H_" + name], w = intri["W_" + name];
    if (!h.empty() && !w.empty() && h.isInt() && w.isInt()) {
      camera.width = static_cast<int>(w);
      camera.height = static_cast<int>(h);
    } else if (options.width > 0) {
      camera.width = options.width;
      camera.height = options.height;
    } else {
      const cv::Size size = ImageSizeNextTo(intri_path.parent_path(), name);
      if (size.empty())
        ThrowInvalid(in_where, ": no image size (no 'H_", name, "'/'W_", name,
                     "' fields, no images/", name, "/ or videos/", name,
                     ".* next to it): give it with --size WxH");
      camera.width = size.width;
      camera.height = size.height;
    }

    std::string r_field = "Rot_" + name;
    cv::Mat R = MatrixField(extri, r_field, ex_where, /*required=*/false);
    if (R.empty()) {
      r_field = "R_" + name;
      R = MatrixField(extri, r_field, ex_where, /*required=*/false);
      if (R.empty())
        ThrowInvalid(ex_where, ": missing field 'Rot_", name, "' (or 'R_", name, "')");
      if (R.total() == 3) {
        cv::Mat matrix;
        cv::Rodrigues(R.reshape(1, 3), matrix);
        R = matrix;
      }
    }
    if (R.rows != 3 || R.cols != 3)
      ThrowInvalid(ex_where, ": field '", r_field, "': expected 3x3, got ", R.rows, "x", R.cols);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) camera.R(r, c) = R.at<double>(r, c);
    const cv::Mat T = MatrixField(extri, "T_" + name, ex_where);
    if (T.total() != 3)
      ThrowInvalid(ex_where, ": field 'T_", name, "': expected 3x1, got ", T.rows, "x", T.cols);
    for (int i = 0; i < 3; ++i) camera.t[i] = T.at<double>(i) * options.translation_scale;
    CheckCamera(camera, Concat(intri_path.string(), " + ", extri_path.filename().string(),
                               ": camera '", name, "'"));
    calibration.cameras.push_back(std::move(camera));
  }
  return calibration;
}

namespace {

// One pixel of rounding either way: 1004x1004 -> 502x502, 1920x1080 -> 640x360 or 1280x720.
bool SameAspect(long W, long H, long width, long height) {
  return std::abs(width * H - height * W) <= std::max(W, H);
}

}  // namespace

std::string ResizeHint(const std::string& what, int width, int height, const Camera& camera) {
  if (what.rfind("frame", 0) != 0 || camera.width <= 0 || camera.height <= 0 ||
      !SameAspect(camera.width, camera.height, width, height))
    return "";
  return Concat("; the aspect ratio is the same: if the frames were resized after calibrating, "
                "'meshcap calib convert calibration.json fitted.json --fit-frames .' in the "
                "capture folder rescales each camera's intrinsics to its frames (then use "
                "fitted.json as calibration.json)");
}

std::vector<std::string> FitCamerasToFrames(Calibration* calibration,
                                            const fs::path& capture_root) {
  const Capture capture = OpenCapture(capture_root, {.check_frame_sizes = false});
  std::vector<std::string> rescaled;
  for (Camera& camera : calibration->cameras) {
    const CameraSource* source = nullptr;
    for (const CameraSource& s : capture.cameras)
      if (s.name == camera.name) source = &s;
    if (source == nullptr) continue;  // no frames of it there
    int width = 0, height = 0;
    std::string where;
    if (source->kind == FrameSourceKind::kImageFolder) {
      where = source->frames.front().string();
      std::string problem;
      const cv::Mat first = DecodeImageFile(source->frames.front(), cv::IMREAD_UNCHANGED, &problem);
      if (first.empty())
        ThrowInvalid(where, ": camera '", camera.name, "': cannot read frame 0 (", problem, ")");
      width = first.cols, height = first.rows;
    } else {
      where = source->video.string();
      cv::VideoCapture reader;
      if (!OpenVideo(&reader, source->video))
        ThrowInvalid(where, ": camera '", camera.name, "': cannot open the video");
      width = static_cast<int>(reader.get(cv::CAP_PROP_FRAME_WIDTH));
      height = static_cast<int>(reader.get(cv::CAP_PROP_FRAME_HEIGHT));
    }
    if (width == camera.width && height == camera.height) continue;
    ResizeCamera(&camera, width, height, where);
    rescaled.push_back(camera.name);
  }
  return rescaled;
}

void ResizeCamera(Camera* camera, int width, int height, const std::string& where) {
  const long W = camera->width, H = camera->height;
  if (!SameAspect(W, H, width, height))
    ThrowInvalid(where, ": camera '", camera->name, "' is ", W, "x", H, ": resizing it to ", width,
                 "x", height, " would change its aspect ratio (a resize keeps it)");
  const double sx = static_cast<double>(width) / W, sy = static_cast<double>(height) / H;
  Eigen::Matrix3d& K = camera->K;
  K(0, 0) *= sx;
  K(0, 1) *= sx;
  K(0, 2) = (K(0, 2) + 0.5) * sx - 0.5;
  K(1, 1) *= sy;
  K(1, 2) = (K(1, 2) + 0.5) * sy - 0.5;
  camera->width = width;
  camera->height = height;
}

namespace {

Calibration ReadAnyFormat(const fs::path& path, const CalibrationImportOptions& options) {
  auto lower = [](std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
  };
  // A calibration.json is read as it is: the options convert the other formats only, so one
  // that changes something is named instead of being dropped without a word.
  auto json = [&](const fs::path& file) {
    Calibration calibration = ReadCalibrationJson(file);
    const CalibrationImportOptions defaults;
    std::vector<std::string> given;
    if (options.fps != defaults.fps) given.emplace_back("fps");
    if (options.translation_scale != defaults.translation_scale) given.emplace_back("scale");
    if (options.width != defaults.width) given.emplace_back("size");
    std::string ignored;
    for (const std::string& name : given) ignored += (ignored.empty() ? "" : ", ") + name;
    if (!ignored.empty())
      calibration.warnings.push_back(
          Concat(file.string(), ": read as it is, without the ", ignored,
                 " given: they convert .toml and EasyMocap files only"));
    return calibration;
  };
  if (fs::is_directory(path)) {
    // The formats to convert come first: calibration.json is what converting writes, often
    // into this same folder, and reading it would ignore the files beside it and the options.
    // Each of the pair by itself: .yml, else .yaml (a folder may mix them).
    auto easymocap = [&](const char* stem) {
      const fs::path yml = path / (std::string(stem) + ".yml");
      return fs::is_regular_file(yml) ? yml : path / (std::string(stem) + ".yaml");
    };
    const fs::path intri = easymocap("intri"), extri = easymocap("extri");
    if (fs::is_regular_file(intri) || fs::is_regular_file(extri))
      return ReadCalibrationEasyMocap(intri, extri, options);
    std::vector<fs::path> tomls;
    for (const auto& entry : fs::directory_iterator(path))
      if (entry.is_regular_file() && lower(entry.path().extension().string()) == ".toml")
        tomls.push_back(entry.path());
    if (tomls.size() == 1) return ReadCalibrationToml(tomls.front(), options);
    if (tomls.size() > 1)
      ThrowInvalid(path.string(), ": several .toml files; name the calibration file");
    if (fs::is_regular_file(path / "calibration.json")) return json(path / "calibration.json");
    ThrowInvalid(path.string(), ": no calibration found (intri.yml + extri.yml, a "
                                "Pose2Sim/Anipose .toml, or calibration.json)");
  }
  if (!fs::exists(path)) ThrowInvalid(path.string(), ": no such file");
  const std::string ext = lower(path.extension().string());
  const std::string file = lower(path.filename().string());
  if (ext == ".json") return json(path);
  if (ext == ".toml") return ReadCalibrationToml(path, options);
  if (file == "intri.yml" || file == "intri.yaml")
    return ReadCalibrationEasyMocap(path, path.parent_path() / ("extri" + path.extension().string()),
                                    options);
  if (file == "extri.yml" || file == "extri.yaml")
    return ReadCalibrationEasyMocap(path.parent_path() / ("intri" + path.extension().string()),
                                    path, options);
  ThrowInvalid(path.string(), ": unknown calibration format (expected .json, .toml, intri.yml "
                              "or extri.yml)");
}

}  // namespace

Calibration ReadCalibrationAny(const fs::path& path, const CalibrationImportOptions& options) {
  Calibration calibration = ReadAnyFormat(path, options);
  if (options.resize_width > 0)
    for (Camera& camera : calibration.cameras)
      ResizeCamera(&camera, options.resize_width, options.resize_height, path.string());
  // The cameras rescaled show in the sizes the result lists; none is worth a word.
  if (!options.fit_frames.empty() && FitCamerasToFrames(&calibration, options.fit_frames).empty())
    calibration.warnings.push_back(Concat(options.fit_frames.string(),
                                          ": every camera's frames are the size it says: nothing "
                                          "rescaled"));
  return calibration;
}

}  // namespace meshcap
