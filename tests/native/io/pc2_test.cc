#include "io/pc2.h"

#include <gtest/gtest.h>

#include "test_support.h"
#include "util/error.h"

namespace meshcap {
namespace {

TEST(Pc2, RoundTripKeepsHeaderAndSamples) {
  const auto path = testing::ScratchDir("pc2_roundtrip") / "anim.pc2";
  PointsF a(2, 3), b(2, 3);
  a << 0, 1, 2, 3, 4, 5;
  b << -1, -2, -3, 0.5f, 0.25f, 0.125f;
  {
    Pc2Writer writer(path, 2, 1.0f);
    writer.Append(a);
    writer.Append(b);
  }
  // 32-byte header + 2 samples x 2 points x 3 floats.
  EXPECT_EQ(std::filesystem::file_size(path), 32u + 2 * 2 * 3 * 4);
  const Pc2 pc2 = ReadPc2(path);
  EXPECT_EQ(pc2.start_frame, 1.0f);
  EXPECT_EQ(pc2.sample_rate, 1.0f);
  ASSERT_EQ(pc2.samples.size(), 2u);
  EXPECT_EQ(pc2.samples[0], a);
  EXPECT_EQ(pc2.samples[1], b);
}

TEST(Pc2, SampleWithTheWrongPointCountIsRejected) {
  const auto path = testing::ScratchDir("pc2_count") / "anim.pc2";
  Pc2Writer writer(path, 3, 0.0f);
  EXPECT_THROW(writer.Append(PointsF(2, 3)), std::invalid_argument);
}

TEST(Pc2, TruncatedFileIsRejected) {
  const auto path = testing::ScratchDir("pc2_truncated") / "anim.pc2";
  {
    Pc2Writer writer(path, 4, 0.0f);
    writer.Append(PointsF::Zero(4, 3));
  }
  std::filesystem::resize_file(path, 40);
  EXPECT_THROW(ReadPc2(path), std::invalid_argument);
}

TEST(Pc2Writer, AnExceptionWhileWritingKeepsThePreviousCache) {
  const std::filesystem::path dir = testing::ScratchDir("pc2_unwound");
  testing::WriteText(dir / "anim.pc2", "previous");
  try {
    Pc2Writer writer(dir / "anim.pc2", 2, 0.0f);
    writer.Append(PointsF::Zero(2, 3));
    throw std::runtime_error("the deformation failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(testing::ReadFile(dir / "anim.pc2"), "previous");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"anim.pc2"});
}

TEST(Pc2Writer, AFullDiskIsAnErrorNamingTheCache) {
  const std::filesystem::path dir = testing::ScratchDir("pc2_full");
  testing::WriteText(dir / "anim.pc2", "previous");
  std::string message;
  {
    testing::FileSizeLimit limit(4096);
    message = testing::InvalidArgumentMessage([&] {
      Pc2Writer writer(dir / "anim.pc2", 1000, 0.0f);
      for (int i = 0; i < 10; ++i) writer.Append(PointsF::Zero(1000, 3));
      writer.Close();
    });
  }
  EXPECT_NE(message.find((dir / "anim.pc2").string()), std::string::npos) << message;
  EXPECT_EQ(testing::ReadFile(dir / "anim.pc2"), "previous");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"anim.pc2"});
}

}  // namespace
}  // namespace meshcap
