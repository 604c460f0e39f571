#include "io/npy.h"

#include <gtest/gtest.h>

#include "test_support.h"

namespace meshcap {
namespace {

TEST(Npy, Float32RoundTripKeepsShapeAndValues) {
  const std::vector<float> values = {1.5f, -2.0f, 3.25f, 0.0f, 1e-7f, 42.0f};
  const auto path = testing::ScratchDir("npy_roundtrip") / "a.npy";
  WriteNpy(path, NpyArray::Float32({2, 3}, values.data()));
  const NpyArray read = ReadNpy(path);
  EXPECT_EQ(read.dtype, "<f4");
  EXPECT_EQ(read.shape, (std::vector<size_t>{2, 3}));
  EXPECT_EQ(read.ToFloat(), values);
}

TEST(Npy, HeaderIsPaddedTo64Bytes) {
  const float value = 1.0f;
  const auto path = testing::ScratchDir("npy_header") / "a.npy";
  WriteNpy(path, NpyArray::Float32({1}, &value));
  EXPECT_EQ((std::filesystem::file_size(path) - 4) % 64, 0u);
  EXPECT_GT(std::filesystem::file_size(path), 64u);
}

TEST(Npz, MembersRoundTrip) {
  const std::vector<int32_t> frames = {0, 1, 2};
  const bool selected[2] = {true, false};
  const auto path = testing::ScratchDir("npz_roundtrip") / "t.npz";
  WriteNpz(path, {{"frames", NpyArray::Int32({3}, frames.data())},
                  {"selected", NpyArray::Bool({2}, selected)}});
  const auto arrays = ReadNpz(path);
  ASSERT_EQ(arrays.size(), 2u);
  EXPECT_EQ(arrays[0].first, "frames");
  EXPECT_EQ(arrays[0].second.shape, (std::vector<size_t>{3}));
  EXPECT_EQ(arrays[0].second.bytes.size(), 12u);
  EXPECT_EQ(arrays[1].first, "selected");
  EXPECT_EQ(arrays[1].second.dtype, "|b1");
  EXPECT_EQ(arrays[1].second.bytes[0], 1);
  EXPECT_EQ(arrays[1].second.bytes[1], 0);
}

TEST(Npy, TruncatedFileIsRejected) {
  const auto dir = testing::ScratchDir("npy_truncated");
  const std::vector<float> values(100, 1.0f);
  WriteNpy(dir / "a.npy", NpyArray::Float32({100}, values.data()));
  std::filesystem::resize_file(dir / "a.npy", 200);
  EXPECT_THROW(ReadNpy(dir / "a.npy"), std::invalid_argument);
}

TEST(Npy, AnIntegerArrayReadAsFloatNamesItsFile) {
  const auto dir = testing::ScratchDir("npy_dtype");
  const std::vector<int32_t> values = {1, 2, 3};
  WriteNpy(dir / "vertices.npy", NpyArray::Int32({3}, values.data()));
  WriteNpz(dir / "tracks.npz", {{"positions", NpyArray::Int32({3}, values.data())}});
  try {
    ReadNpy(dir / "vertices.npy").ToFloat();
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "vertices.npy").string() + ": expected a float"),
              std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'<i4'"), std::string::npos) << e.what();
  }
  try {
    ReadNpz(dir / "tracks.npz").front().second.ToFloat();
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "tracks.npz").string() + ":positions"),
              std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshcap
