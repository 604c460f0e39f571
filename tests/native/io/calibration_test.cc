#include "io/calibration.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace meshcap {
namespace {

using nlohmann::json;

json ValidCalibration() {
  return json::parse(R"({
    "format": "meshcap.calibration.v1",
    "fps": 25.0,
    "cameras": [
      {"name": "cam00", "width": 1004, "height": 1004,
       "K": [[1200.0, 0.0, 502.0], [0.0, 1200.0, 502.0], [0.0, 0.0, 1.0]],
       "dist": [0.0, 0.0, 0.0, 0.0, 0.0],
       "R": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
       "t": [0.0, 0.0, 3.0]},
      {"name": "cam01", "width": 1004, "height": 1004,
       "K": [[1100.0, 0.0, 500.0], [0.0, 1100.0, 501.0], [0.0, 0.0, 1.0]],
       "dist": [-0.1, 0.01],
       "R": [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
       "t": [0.5, 0.0, 3.0]}
    ]})");
}

TEST(Calibration, ParsesTheSpecExample) {
  const Calibration calibration = ParseCalibrationJson(ValidCalibration().dump(), "calib.json");
  ASSERT_EQ(calibration.cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(calibration.fps, 25.0);
  const Camera& camera = calibration.cameras[1];
  EXPECT_EQ(camera.name, "cam01");
  EXPECT_EQ(camera.width, 1004);
  EXPECT_DOUBLE_EQ(camera.K(0, 0), 1100.0);
  EXPECT_DOUBLE_EQ(camera.K(1, 2), 501.0);
  EXPECT_DOUBLE_EQ(camera.R(0, 1), -1.0);
  EXPECT_DOUBLE_EQ(camera.t.x(), 0.5);
  // A shorter dist list means the remaining coefficients are zero.
  EXPECT_DOUBLE_EQ(camera.dist[0], -0.1);
  EXPECT_DOUBLE_EQ(camera.dist[1], 0.01);
  EXPECT_DOUBLE_EQ(camera.dist[4], 0.0);
  EXPECT_EQ(calibration.Find("cam00"), &calibration.cameras[0]);
  EXPECT_EQ(calibration.Find("nope"), nullptr);
}

TEST(Calibration, WriteThenReadGivesTheSameCameras) {
  const Calibration original = ParseCalibrationJson(ValidCalibration().dump(), "calib.json");
  const auto path = testing::ScratchDir("calibration_roundtrip") / "calibration.json";
  WriteCalibrationJson(original, path);
  const Calibration copy = ReadCalibrationJson(path);
  ASSERT_EQ(copy.cameras.size(), original.cameras.size());
  for (size_t i = 0; i < copy.cameras.size(); ++i) {
    EXPECT_EQ(copy.cameras[i].name, original.cameras[i].name);
    EXPECT_EQ(copy.cameras[i].K, original.cameras[i].K);
    EXPECT_EQ(copy.cameras[i].R, original.cameras[i].R);
    EXPECT_EQ(copy.cameras[i].t, original.cameras[i].t);
    EXPECT_EQ(copy.cameras[i].dist, original.cameras[i].dist);
  }
}

// A full disk (a file size limit) while calibration.json is written: the previous one stays
// whole and no temporary is left.
TEST(Calibration, AFailedWriteKeepsThePreviousFile) {
  const Calibration calibration = ParseCalibrationJson(ValidCalibration().dump(), "calib.json");
  const auto dir = testing::ScratchDir("calibration_full");
  testing::WriteText(dir / "calibration.json", "previous calibration");
  std::string message;
  {
    testing::FileSizeLimit limit(200);  // the file is about 1 KB
    message = testing::InvalidArgumentMessage(
        [&] { WriteCalibrationJson(calibration, dir / "calibration.json"); });
  }
  EXPECT_EQ(message.rfind((dir / "calibration.json").string() + ": writing failed", 0), 0u)
      << message;
  EXPECT_EQ(testing::ReadFile(dir / "calibration.json"), "previous calibration");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"calibration.json"});
}

struct BadCase {
  const char* name;
  std::function<void(json&)> spoil;
  const char* expected;  // a part of the error message
};

void PrintTo(const BadCase& bad_case, std::ostream* out) { *out << bad_case.name; }

class BadCalibration : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadCalibration, IsRejectedWithAMessageNamingFileCameraAndField) {
  json calibration = ValidCalibration();
  GetParam().spoil(calibration);
  try {
    ParseCalibrationJson(calibration.dump(), "studio/calibration.json");
    FAIL() << "accepted a calibration with " << GetParam().name;
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("studio/calibration.json"), std::string::npos) << message;
    EXPECT_NE(message.find(GetParam().expected), std::string::npos) << message;
  }
}

// "NaN" cannot be written in JSON; a non-finite number arrives as a huge literal (1e999).
const BadCase kBadCases[] = {
    {"no format", [](json& c) { c.erase("format"); }, "missing field 'format'"},
    {"wrong format", [](json& c) { c["format"] = "other.v2"; }, "field 'format'"},
    {"no cameras", [](json& c) { c.erase("cameras"); }, "missing field 'cameras'"},
    {"empty cameras", [](json& c) { c["cameras"] = json::array(); }, "field 'cameras'"},
    {"missing K", [](json& c) { c["cameras"][1].erase("K"); }, "camera 'cam01': missing field 'K'"},
    {"missing name", [](json& c) { c["cameras"][1].erase("name"); }, "camera 1: missing field 'name'"},
    {"K 2x3", [](json& c) { c["cameras"][0]["K"].erase(2); }, "camera 'cam00': field 'K': expected a 3x3"},
    {"K row short", [](json& c) { c["cameras"][0]["K"][1] = {0, 1}; }, "camera 'cam00': field 'K': expected a 3x3"},
    {"R not a rotation", [](json& c) { c["cameras"][1]["R"][0][0] = 2.0; }, "camera 'cam01': field 'R': not a rotation"},
    {"R a reflection", [](json& c) { c["cameras"][0]["R"][2][2] = -1.0; }, "camera 'cam00': field 'R': not a rotation"},
    {"negative focal", [](json& c) { c["cameras"][0]["K"][0][0] = -5.0; }, "camera 'cam00': field 'K': focal lengths"},
    {"zero focal", [](json& c) { c["cameras"][1]["K"][1][1] = 0.0; }, "camera 'cam01': field 'K': focal lengths"},
    {"t of 2", [](json& c) { c["cameras"][1]["t"] = {1.0, 2.0}; }, "camera 'cam01': field 't': expected an array of 3"},
    {"t a string", [](json& c) { c["cameras"][1]["t"][2] = "3"; }, "camera 'cam01': field 't'[2]: expected a number"},
    {"dist of 6", [](json& c) { c["cameras"][0]["dist"] = {0, 0, 0, 0, 0, 0}; }, "camera 'cam00': field 'dist'"},
    {"width 0", [](json& c) { c["cameras"][0]["width"] = 0; }, "camera 'cam00': field 'width'"},
    {"height float", [](json& c) { c["cameras"][0]["height"] = 10.5; }, "camera 'cam00': field 'height'"},
    {"duplicate name", [](json& c) { c["cameras"][1]["name"] = "cam00"; }, "camera 'cam00': duplicate"},
    {"name with a slash", [](json& c) { c["cameras"][1]["name"] = "rig/cam01"; },
     "camera 'rig/cam01': field 'name': not a file name"},
    {"name dot dot", [](json& c) { c["cameras"][1]["name"] = ".."; },
     "camera '..': field 'name': not a file name"},
    {"fps negative", [](json& c) { c["fps"] = -25; }, "field 'fps'"},
};

INSTANTIATE_TEST_SUITE_P(Table, BadCalibration, ::testing::ValuesIn(kBadCases),
                         [](const auto& info) {
                           std::string name = info.param.name;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

TEST(Calibration, NumberOverflowIsRejected) {
  // JSON has no NaN or infinity; a literal too large for a double is the way one arrives.
  std::string text = ValidCalibration().dump();
  text.replace(text.find("3.0]"), 3, "1e999");
  try {
    ParseCalibrationJson(text, "calibration.json");
    FAIL() << "accepted an infinite translation";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("calibration.json: not valid JSON"),
              std::string::npos)
        << error.what();
    EXPECT_NE(std::string(error.what()).find("1e999"), std::string::npos) << error.what();
  }
}

TEST(Calibration, NonFiniteValueInACameraIsRejected) {
  Camera camera;
  camera.width = camera.height = 10;
  camera.t.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(CheckCamera(camera, "cam"), std::invalid_argument);
}

TEST(Calibration, UnknownFieldsAreAcceptedWithAWarningNamingCameraAndField) {
  // A misspelled optional field left its default silently: no distortion, 25 fps.
  json c = ValidCalibration();
  c.erase("fps");
  c["fsp"] = 50.0;
  c["cameras"][1].erase("dist");
  c["cameras"][1]["dsit"] = {-0.1, 0.01};
  c["cameras"][0]["serial"] = "A123";  // another tool's field: accepted, named, no guess
  const Calibration calibration = ParseCalibrationJson(c.dump(), "calib.json");
  EXPECT_DOUBLE_EQ(calibration.fps, 25.0);
  EXPECT_EQ(calibration.cameras[1].dist[0], 0.0);
  ASSERT_EQ(calibration.warnings.size(), 3u);
  EXPECT_EQ(calibration.warnings[0],
            "calib.json: unknown field 'fsp' ignored (did you mean 'fps'?)");
  EXPECT_EQ(calibration.warnings[1], "calib.json: camera 'cam00': unknown field 'serial' ignored");
  EXPECT_EQ(calibration.warnings[2],
            "calib.json: camera 'cam01': unknown field 'dsit' ignored (did you mean 'dist'?)");
  // The spec's example has none.
  EXPECT_TRUE(ParseCalibrationJson(ValidCalibration().dump(), "calib.json").warnings.empty());
}

TEST(Calibration, InvalidJsonNamesTheFile) {
  EXPECT_THROW(
      {
        try {
          ParseCalibrationJson("{\"format\": ", "broken.json");
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("broken.json: not valid JSON"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
}

TEST(Calibration, MissingFileNamesThePath) {
  try {
    ReadCalibrationJson("/nonexistent/calibration.json");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/calibration.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace meshcap
