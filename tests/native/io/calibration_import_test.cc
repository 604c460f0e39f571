#include "io/calibration_import.h"

#include <gtest/gtest.h>

#include <fstream>
#include <cstring>
#include <sstream>

#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

fs::path Data() { return testing::SourceDir() / "tests" / "data" / "calibration"; }

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void ExpectMatrix(const Eigen::Matrix3d& actual, const Eigen::Matrix3d& expected,
                  double tolerance = 0) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(actual(r, c), expected(r, c), tolerance) << "(" << r << ", " << c << ")";
}

TEST(TomlSubset, ParsesTablesValuesArraysAndComments) {
  const auto tables = ParseToml(
      "top = 1\n[a]\nx = -1.5e2 # comment\ns = \"q\\\"x\" \nt = 'lit\\n'\nb = true\n"
      "m = [[1, 2,],\n  [3, 4]]\n[\"b c\".d]\nk = 1_000\n",
      "t.toml");
  ASSERT_EQ(tables.size(), 3u);
  EXPECT_EQ(tables[0].name, "");
  EXPECT_EQ(tables[1].name, "a");
  EXPECT_EQ(std::get<double>(tables[1].Find("x")->value), -150.0);
  EXPECT_EQ(std::get<std::string>(tables[1].Find("s")->value), "q\"x");
  EXPECT_EQ(std::get<std::string>(tables[1].Find("t")->value), "lit\\n");
  EXPECT_TRUE(std::get<bool>(tables[1].Find("b")->value));
  const auto& m = std::get<TomlValue::Array>(tables[1].Find("m")->value);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(std::get<double>(std::get<TomlValue::Array>(m[1].value)[0].value), 3.0);
  EXPECT_EQ(tables[2].name, "b c.d");
  EXPECT_EQ(std::get<double>(tables[2].Find("k")->value), 1000.0);
}

TEST(TomlSubset, SyntaxErrorsNameFileAndLine) {
  EXPECT_NE(testing::InvalidArgumentMessage([] { ParseToml("[a]\nx = [1, 2\ny = 3\n", "f.toml"); })
                .find("f.toml:3: expected ',' or ']' in an array"),
            std::string::npos);
  EXPECT_NE(testing::InvalidArgumentMessage([] { ParseToml("[a]\nx = 1\nx = 2\n", "f.toml"); })
                .find("f.toml:3: duplicate key 'x' in [a]"),
            std::string::npos);
  EXPECT_NE(testing::InvalidArgumentMessage([] { ParseToml("x = \"open\n", "f.toml"); }).find("f.toml:1: unterminated"),
            std::string::npos);
  EXPECT_NE(testing::InvalidArgumentMessage([] { ParseToml("x = nope\n", "f.toml"); })
                .find("f.toml:1: expected a value, got 'nope'"),
            std::string::npos);
}

TEST(CalibrationImport, Pose2SimTomlGivesTheKnownCameras) {
  const Calibration calibration = ReadCalibrationToml(Data() / "pose2sim.toml", {.fps = 50});
  EXPECT_EQ(calibration.fps, 50);
  ASSERT_EQ(calibration.cameras.size(), 2u);
  const Camera& a = calibration.cameras[0];
  EXPECT_EQ(a.name, "cam_01");
  EXPECT_EQ(a.width, 1920);
  EXPECT_EQ(a.height, 1080);
  Eigen::Matrix3d K;
  K << 1500, 0, 959.5, 0, 1510, 539.5, 0, 0, 1;
  ExpectMatrix(a.K, K);
  EXPECT_EQ(a.dist[0], -0.05);
  EXPECT_EQ(a.dist[1], 0.01);
  EXPECT_EQ(a.dist[2], 0.001);
  EXPECT_EQ(a.dist[3], -0.002);
  EXPECT_EQ(a.dist[4], 0.0);
  Eigen::Matrix3d R;  // 90 degrees about z
  R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  ExpectMatrix(a.R, R, 1e-15);
  EXPECT_EQ(a.t, Eigen::Vector3d(0.1, -0.2, 3.5));
  const Camera& b = calibration.cameras[1];
  EXPECT_EQ(b.name, "cam_02");
  EXPECT_EQ(b.width, 1280);
  EXPECT_EQ(b.K(0, 2), 639.5);
  ExpectMatrix(b.R, Eigen::Matrix3d::Identity());
  EXPECT_EQ(b.t, Eigen::Vector3d(0, 0, 4));
}

TEST(CalibrationImport, TranslationScaleConvertsUnits) {
  const Calibration calibration =
      ReadCalibrationToml(Data() / "pose2sim.toml", {.translation_scale = 0.001});
  EXPECT_NEAR(calibration.cameras[1].t.z(), 0.004, 1e-15);
}

TEST(CalibrationImport, EasyMocapGivesTheKnownCameras) {
  const fs::path dir = Data() / "easymocap";
  const Calibration calibration = ReadCalibrationEasyMocap(dir / "intri.yml", dir / "extri.yml");
  ASSERT_EQ(calibration.cameras.size(), 2u);
  const Camera& a = calibration.cameras[0];
  EXPECT_EQ(a.name, "01");
  EXPECT_EQ(a.width, 1002);  // W_01
  EXPECT_EQ(a.height, 1004); // H_01
  Eigen::Matrix3d K;
  K << 1200, 0, 501.5, 0, 1201, 502.5, 0, 0, 1;
  ExpectMatrix(a.K, K);
  EXPECT_EQ(a.dist[0], -0.1);
  EXPECT_EQ(a.dist[4], 0.003);
  Eigen::Matrix3d R;  // Rot_01 wins over R_01 (they agree: 90 degrees about x)
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  ExpectMatrix(a.R, R);
  EXPECT_EQ(a.t, Eigen::Vector3d(0.5, 1.0, 2.5));
  const Camera& b = calibration.cameras[1];
  EXPECT_EQ(b.width, 640);  // from images/02/000000.jpg
  EXPECT_EQ(b.height, 480);
  Eigen::Matrix3d half_turn;  // R_02: Rodrigues pi about y
  half_turn << -1, 0, 0, 0, 1, 0, 0, 0, -1;
  ExpectMatrix(b.R, half_turn, 1e-12);
  EXPECT_EQ(b.t, Eigen::Vector3d(0, 0, 5));
}

TEST(CalibrationImport, AnyDispatchesOnExtensionAndFolder) {
  EXPECT_EQ(ReadCalibrationAny(Data() / "pose2sim.toml").cameras.size(), 2u);
  EXPECT_EQ(ReadCalibrationAny(Data() / "easymocap").cameras[0].name, "01");
  EXPECT_EQ(ReadCalibrationAny(Data() / "easymocap" / "extri.yml").cameras[1].name, "02");
  // calibration.json round trip through the converter's writer.
  const fs::path dir = testing::ScratchDir("import_any");
  WriteCalibrationJson(ReadCalibrationAny(Data() / "pose2sim.toml"), dir / "calibration.json");
  const Calibration json = ReadCalibrationAny(dir);
  ASSERT_EQ(json.cameras.size(), 2u);
  EXPECT_EQ(json.cameras[0].K(1, 1), 1510);
  EXPECT_NE(testing::InvalidArgumentMessage([&] { ReadCalibrationAny(dir / "calib.xyz"); }).find("no such file"),
            std::string::npos);
  testing::WriteText(dir / "calib.xyz", "?");
  EXPECT_NE(testing::InvalidArgumentMessage([&] { ReadCalibrationAny(dir / "calib.xyz"); })
                .find("calib.xyz: unknown calibration format"),
            std::string::npos);
}

// Frames resized after calibrating: K follows them, so a point's pixel in a resized frame is its
// pixel in the original frame resized, (p + 0.5) s - 0.5, distortion included.
TEST(CalibrationImport, ResizeRescalesTheIntrinsicsToTheResizedFrames) {
  const Calibration original = ReadCalibrationToml(Data() / "pose2sim.toml");
  const Calibration resized =
      ReadCalibrationAny(Data() / "pose2sim.toml", {.resize_width = 640, .resize_height = 360});
  ASSERT_EQ(resized.cameras.size(), 2u);
  Eigen::Matrix3d K;  // 1920x1080 / 3
  K << 500, 0, 319.5, 0, 1510.0 / 3, 179.5, 0, 0, 1;
  ExpectMatrix(resized.cameras[0].K, K, 1e-12);
  K << 500, 0, 319.5, 0, 500, 179.5, 0, 0, 1;  // 1280x720 / 2
  ExpectMatrix(resized.cameras[1].K, K, 1e-12);
  for (int c = 0; c < 2; ++c) {
    EXPECT_EQ(resized.cameras[c].width, 640);
    EXPECT_EQ(resized.cameras[c].height, 360);
    EXPECT_EQ(resized.cameras[c].dist, original.cameras[c].dist);
  }
  const double s = 1.0 / 3;
  for (const Eigen::Vector3d& X : {Eigen::Vector3d(0.2, 0.1, 0.5), Eigen::Vector3d(-0.6, 0.4, 0)}) {
    Eigen::Vector2d p, q;
    ASSERT_TRUE(original.cameras[0].Project(X, &p));
    ASSERT_TRUE(resized.cameras[0].Project(X, &q));
    EXPECT_NEAR(q.x(), (p.x() + 0.5) * s - 0.5, 1e-9);
    EXPECT_NEAR(q.y(), (p.y() + 0.5) * s - 0.5, 1e-9);
  }
  // A calibration.json is resized too, without the "read as it is" warning of the others.
  const fs::path dir = testing::ScratchDir("import_resize");
  WriteCalibrationJson(original, dir / "calibration.json");
  const Calibration json =
      ReadCalibrationAny(dir / "calibration.json", {.resize_width = 640, .resize_height = 360});
  ExpectMatrix(json.cameras[1].K, K, 1e-12);
  EXPECT_TRUE(json.warnings.empty());
  // A size of another aspect ratio is a crop, refused naming the camera.
  const std::string message = testing::InvalidArgumentMessage([&] {
    ReadCalibrationAny(Data() / "pose2sim.toml", {.resize_width = 640, .resize_height = 480});
  });
  EXPECT_NE(message.find("pose2sim.toml: camera 'cam_01' is 1920x1080: resizing it to 640x480 "
                         "would change its aspect ratio"),
            std::string::npos)
      << message;
  CalibrationImportOptions half_given;
  half_given.resize_width = 640;
  std::string error;
  EXPECT_FALSE(half_given.Check(&error));
  EXPECT_NE(error.find("resize_width and resize_height must both be positive"), std::string::npos);
}

// A folder that holds calibration.json beside the files it was converted from (converting into
// the capture or EasyMocap folder itself) converts those files again, with the options given:
// reading the calibration.json instead dropped --scale and --fps without a word.
TEST(CalibrationImport, FolderConvertsItsFilesBeforeItsCalibrationJson) {
  const fs::path dir = testing::ScratchDir("import_folder_order");
  for (const char* f : {"intri.yml", "extri.yml"})
    fs::copy_file(Data() / "easymocap" / f, dir / f, fs::copy_options::overwrite_existing);
  const CalibrationImportOptions size{.width = 640, .height = 480};
  WriteCalibrationJson(ReadCalibrationAny(dir, size), dir / "calibration.json");
  CalibrationImportOptions options = size;
  options.translation_scale = 0.001;
  options.fps = 50;
  const Calibration again = ReadCalibrationAny(dir, options);
  EXPECT_EQ(again.fps, 50);
  EXPECT_DOUBLE_EQ(again.cameras[0].t.z(), 0.0025);  // T_01 = (0.5, 1.0, 2.5) x 0.001
  // The .yaml spelling of the pair is found in a folder too (it was as a file only).
  const fs::path yaml = testing::ScratchDir("import_folder_yaml");
  for (const char* f : {"intri", "extri"})
    fs::copy_file(Data() / "easymocap" / (std::string(f) + ".yml"),
                  yaml / (std::string(f) + ".yaml"), fs::copy_options::overwrite_existing);
  EXPECT_EQ(ReadCalibrationAny(yaml, size).cameras[0].name, "01");
  // ... and a mixed pair (intri.yaml beside extri.yml), which looked for intri.yml.
  const fs::path mixed = testing::ScratchDir("import_folder_mixed");
  fs::copy_file(Data() / "easymocap" / "intri.yml", mixed / "intri.yaml",
                fs::copy_options::overwrite_existing);
  fs::copy_file(Data() / "easymocap" / "extri.yml", mixed / "extri.yml",
                fs::copy_options::overwrite_existing);
  EXPECT_EQ(ReadCalibrationAny(mixed, size).cameras[0].name, "01");
  // A calibration.json alone is read as it is, naming the options it does not apply.
  const fs::path json = testing::ScratchDir("import_folder_json");
  fs::copy_file(dir / "calibration.json", json / "calibration.json",
                fs::copy_options::overwrite_existing);
  const Calibration as_is = ReadCalibrationAny(json, options);
  EXPECT_EQ(as_is.fps, 25);
  EXPECT_DOUBLE_EQ(as_is.cameras[0].t.z(), 2.5);
  ASSERT_EQ(as_is.warnings.size(), 1u);
  EXPECT_NE(as_is.warnings[0].find("calibration.json: read as it is, without the fps, scale, "
                                   "size given"),
            std::string::npos)
      << as_is.warnings[0];
  EXPECT_TRUE(ReadCalibrationAny(json / "calibration.json").warnings.empty());
}

// Each bad Pose2Sim file: (what is changed, the expected message part).
struct BadToml {
  const char* name;
  const char* from;
  const char* to;
  const char* message;
};

class BadTomlFile : public ::testing::TestWithParam<BadToml> {};

TEST_P(BadTomlFile, NamesFileCameraAndField) {
  std::string text = ReadText(Data() / "pose2sim.toml");
  const BadToml& bad = GetParam();
  const size_t at = text.find(bad.from);
  ASSERT_NE(at, std::string::npos) << bad.from;
  text.replace(at, std::strlen(bad.from), bad.to);
  const std::string message = testing::InvalidArgumentMessage([&] { ParseCalibrationToml(text, "bad.toml"); });
  EXPECT_NE(message.find(bad.message), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadTomlFile,
    ::testing::Values(
        BadToml{"no_translation", "translation = [ 0.1, -0.2, 3.5]\n", "",
                "bad.toml: camera 'cam_01': missing field 'translation'"},
        BadToml{"matrix_2_rows", "[ 0.0, 1510.0, 539.5], [ 0.0, 0.0, 1.0]]",
                "[ 0.0, 1510.0, 539.5]]",
                "bad.toml: camera 'cam_01': field 'matrix': expected a 3x3 array"},
        BadToml{"matrix_short_row", "[ 0.0, 1510.0, 539.5]", "[ 0.0, 1510.0]",
                "bad.toml: camera 'cam_01': field 'matrix' row 1: expected an array of 3"},
        BadToml{"size_fraction", "size = [ 1920.0, 1080.0]", "size = [ 1920.5, 1080.0]",
                "bad.toml: camera 'cam_01': field 'size': expected [width, height]"},
        BadToml{"rotation_string", "rotation = [ 0.0, 0.0, 1.5707963267948966]",
                "rotation = [ 0.0, \"x\", 1.0]",
                "bad.toml: camera 'cam_01': field 'rotation'[1]: expected a number"},
        BadToml{"too_many_distortions", "distortions = [ -0.05, 0.01, 0.001, -0.002]",
                "distortions = [ 1, 2, 3, 4, 5, 6]",
                "bad.toml: camera 'cam_01': field 'distortions': expected an array of 0 to 5"},
        BadToml{"negative_focal", "[ 1500.0, 0.0, 959.5]", "[ -1500.0, 0.0, 959.5]",
                "bad.toml: camera 'cam_01': field 'K': focal lengths"},
        BadToml{"fisheye", "fisheye = false\n\n[cam_02]", "fisheye = true\n\n[cam_02]",
                "bad.toml: camera 'cam_01': field 'fisheye'"},
        BadToml{"duplicate_name", "name = \"cam_02\"", "name = \"cam_01\"",
                "bad.toml: camera 'cam_01': duplicate camera name"},
        BadToml{"syntax", "error = 0.0", "error = 0.0 0.1", "bad.toml:26: unexpected '0'"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(CalibrationImport, TomlWithoutCamerasIsRejected) {
  EXPECT_NE(testing::InvalidArgumentMessage([] { ParseCalibrationToml("[metadata]\nerror = 0\n", "m.toml"); })
                .find("m.toml: no camera tables"),
            std::string::npos);
}

// Copies the EasyMocap pair to a scratch folder, replacing `from` with `to` in one of them.
fs::path EasyMocapWith(const std::string& name, const std::string& file, const std::string& from,
                       const std::string& to) {
  const fs::path dir = testing::ScratchDir(name);
  for (const char* f : {"intri.yml", "extri.yml"}) {
    std::string text = ReadText(Data() / "easymocap" / f);
    if (file == f) {
      const size_t at = text.find(from);
      EXPECT_NE(at, std::string::npos) << from;
      if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    testing::WriteText(dir / f, text);
  }
  return dir;
}

TEST(CalibrationImport, BadEasyMocapFilesNameFileCameraAndField) {
  // The scratch copies have no images/ folder: camera 02's size comes from the options.
  auto error = [](const fs::path& dir,
                  CalibrationImportOptions options = {.width = 640, .height = 480}) {
    return testing::InvalidArgumentMessage([&] { ReadCalibrationAny(dir, options); });
  };
  fs::path dir = EasyMocapWith("emc_no_t", "extri.yml", "T_02:", "X_02:");
  EXPECT_NE(error(dir).find("extri.yml: camera '02': missing field 'T_02'"), std::string::npos)
      << error(dir);
  dir = EasyMocapWith("emc_k_shape", "intri.yml", "K_02: !!opencv-matrix\n   rows: 3\n   cols: 3",
                      "K_02: !!opencv-matrix\n   rows: 1\n   cols: 9");
  EXPECT_NE(error(dir).find("intri.yml: camera '02': field 'K_02': expected 3x3, got 1x9"),
            std::string::npos)
      << error(dir);
  // No stored size and no images: the message says how to give it; --size fixes it.
  dir = EasyMocapWith("emc_no_size", "intri.yml", "H_01: 1004\nW_01: 1002\n", "");
  EXPECT_NE(error(dir, {}).find("intri.yml: camera '01': no image size"), std::string::npos)
      << error(dir, {});
  EXPECT_EQ(ReadCalibrationAny(dir, {.width = 1004, .height = 1004}).cameras[0].width, 1004);
  dir = EasyMocapWith("emc_names", "extri.yml", "   - \"02\"\n", "");
  EXPECT_NE(error(dir, {.width = 1, .height = 1})
                .find("extri.yml: camera '02' is in"),
            std::string::npos)
      << error(dir);
  dir = EasyMocapWith("emc_rot", "extri.yml", "data: [ 1.0, 0.0, 0.0, 0.0, 0.0, -1.0,",
                      "data: [ 2.0, 0.0, 0.0, 0.0, 0.0, -1.0,");
  EXPECT_NE(error(dir).find("camera '01': field 'R': not a rotation matrix"), std::string::npos)
      << error(dir);
  dir = EasyMocapWith("emc_inf", "intri.yml", "data: [ 800.0, 0.0, 319.5, 0.0, 800.0, 239.5,",
                      "data: [ .Inf, 0.0, 319.5, 0.0, 800.0, 239.5,");
  EXPECT_NE(error(dir).find("intri.yml: camera '02': field 'K_02': not a finite number"),
            std::string::npos)
      << error(dir);
  // Camera 02 gives its rotation as R_ (Rodrigues), not Rot_: the message names R_02.
  dir = EasyMocapWith("emc_r_shape", "extri.yml",
                      "   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0.0, 3.141592653589793, 0.0 ]",
                      "   rows: 1\n   cols: 2\n   dt: d\n   data: [ 0.0, 3.141592653589793 ]");
  EXPECT_NE(error(dir).find("extri.yml: camera '02': field 'R_02': expected 3x3, got 1x2"),
            std::string::npos)
      << error(dir);
  dir = testing::ScratchDir("emc_garbage");
  testing::WriteText(dir / "intri.yml", "%YAML:1.0\n---\nnames: [ : : \n");
  testing::WriteText(dir / "extri.yml", "%YAML:1.0\n---\n");
  EXPECT_NE(error(dir).find("intri.yml: not a readable OpenCV YAML/XML file"), std::string::npos)
      << error(dir);
}

}  // namespace
}  // namespace meshcap
