// RunPipeline's outputs and checks: what can be found wrong is found before the tracking (the
// scan, its units, the hull's voxel budget, the output folder), and a run that fails or is
// cancelled leaves the previous outputs of OUT as they were.
#include <gtest/gtest.h>

#include <set>
#include <stdexcept>

#include "mesh/mesh_io.h"
#include "pipeline/pipeline.h"
#include "test_support.h"
#include "util/error.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

// The stages a run reported, in order of first appearance.
struct Stages {
  std::vector<std::string> seen;
  ProgressCallback Callback(const std::string& cancel_at = "") {
    return [this, cancel_at](const Progress& p) {
      if (seen.empty() || seen.back() != p.stage) seen.push_back(p.stage);
      return p.stage != cancel_at;
    };
  }
  bool Tracked() const {
    for (const std::string& stage : seen)
      if (stage != "hull") return true;
    return false;
  }
};

PipelineOptions QuickOptions(const fs::path& cache) {
  PipelineOptions options;
  options.run.frame_begin = 0;
  options.run.frame_end = 3;
  options.run.cache_dir = cache;
  return options;
}

fs::path SampleScan() { return testing::SampleCapture() / "scan.obj"; }

TEST(RunPipeline, AScanTooSmallToAlignOrDeformIsRefusedBeforeAnyWork) {
  const fs::path dir = testing::ScratchDir("run_small_scan");
  testing::WriteText(dir / "onetri.obj", "v 0 0 1\nv 0.1 0 1\nv 0 0.1 1\nf 1 2 3\n");
  testing::WriteText(dir / "points.obj", "v 0 0 1\nv 0.1 0 1\nv 0 0.1 1\nv 0 0 1.1\n");
  for (const char* name : {"onetri.obj", "points.obj"}) {
    Stages stages;
    const std::string message = testing::InvalidArgumentMessage([&] {
      RunPipeline(testing::SampleCapture(), dir / name, dir / "out", QuickOptions({}),
                  stages.Callback());
    });
    EXPECT_EQ(message.find((dir / name).string() + ": "), 0u) << message;
    EXPECT_NE(message.find("at least 4 vertices and 4 triangles"), std::string::npos) << message;
    EXPECT_TRUE(stages.seen.empty()) << stages.seen.front();
  }
}

TEST(RunPipeline, AScanInMillimetresIsRefusedBeforeTrackingWithItsRatio) {
  const fs::path dir = testing::ScratchDir("run_mm_scan");
  TriangleMesh scan = ReadTriangleMesh(SampleScan());
  scan.V *= 1000;
  WriteMesh(dir / "mm.obj", scan);
  // Not aligned (--align none), its size is checked as well: it was refused only after the
  // tracking, by the trajectories' distance to it.
  for (const AlignMode mode : {AlignMode::kAuto, AlignMode::kNone}) {
    PipelineOptions options = QuickOptions({});
    options.align.mode = mode;
    Stages stages;
    const std::string message = testing::InvalidArgumentMessage([&] {
      RunPipeline(testing::SampleCapture(), dir / "mm.obj", dir / "out", options,
                  stages.Callback());
    });
    // Measured: the sample's scan is 1.014 times its hull at frame 0 (RMS radius 0.503 m).
    EXPECT_EQ(message.find((dir / "mm.obj").string() + ": the scan is 101"), 0u)
        << AlignModeName(mode) << ": " << message;
    EXPECT_NE(message.find("probably in millimetres: scale it by 0.001"), std::string::npos)
        << message;
    EXPECT_FALSE(stages.Tracked()) << AlignModeName(mode);
  }
  // Alignment off is the way round a hull of poor silhouettes: 4x the hull is refused aligned,
  // but not for its size with --align none (only unit mistakes, beyond 8x, are): it is tracked,
  // then found off the trajectories.
  scan.V /= 250;
  WriteMesh(dir / "x4.obj", scan);
  for (const AlignMode mode : {AlignMode::kAuto, AlignMode::kNone}) {
    PipelineOptions options = QuickOptions({});
    options.align.mode = mode;
    Stages stages;
    std::string message;
    try {
      RunPipeline(testing::SampleCapture(), dir / "x4.obj", dir / "out", options,
                  stages.Callback());
    } catch (const std::exception& e) {
      message = e.what();
    }
    const bool aligned = mode != AlignMode::kNone;
    EXPECT_EQ(message.find("the scan is 4.0"), aligned ? (dir / "x4.obj").string().size() + 2
                                                       : std::string::npos)
        << message;
    EXPECT_EQ(stages.Tracked(), !aligned) << message;
  }
}

TEST(RunPipeline, TheHullsVoxelBudgetIsCheckedBeforeTracking) {
  const fs::path dir = testing::ScratchDir("run_voxel");
  PipelineOptions options = QuickOptions({});
  options.hull.voxel_size = 0.0005;
  Stages stages;
  const std::string message = testing::InvalidArgumentMessage([&] {
    RunPipeline(testing::SampleCapture(), SampleScan(), dir / "out", options, stages.Callback());
  });
  EXPECT_NE(message.find("max_voxels"), std::string::npos) << message;
  EXPECT_FALSE(stages.Tracked());
}

TEST(RunPipeline, UnusableOutputAndCacheFoldersAreRefusedBeforeAnyWork) {
  const fs::path dir = testing::ScratchDir("run_bad_out");
  testing::WriteText(dir / "file", "x");
  Stages stages;
  EXPECT_EQ(testing::InvalidArgumentMessage([&] {
              RunPipeline(testing::SampleCapture(), SampleScan(), dir / "file", QuickOptions({}),
                          stages.Callback());
            }),
            "output folder '" + (dir / "file").string() + "' exists and is not a folder");
  EXPECT_EQ(testing::InvalidArgumentMessage([&] {
              RunPipeline(testing::SampleCapture(), SampleScan(), dir / "out",
                          QuickOptions(dir / "file"), stages.Callback());
            }),
            "cache folder '" + (dir / "file").string() + "' exists and is not a folder");
  std::string full;
  {
    testing::FileSizeLimit limit(0);  // a full disk
    full = testing::InvalidArgumentMessage([&] {
      RunPipeline(testing::SampleCapture(), SampleScan(), dir / "full", QuickOptions({}),
                  stages.Callback());
    });
  }
  EXPECT_EQ(full.find("output folder '" + (dir / "full").string() + "' cannot be written"), 0u)
      << full;
  EXPECT_TRUE(stages.seen.empty()) << stages.seen.front();
}

// A re-run into a folder with a previous run's outputs: cancelled during the deformation, it
// leaves them byte for byte; run to the end, it replaces them all and leaves nothing else.
// The scan is placed 10 cm off the subject (--align none): the run warns about the alignment.
TEST(RunPipeline, ACancelledRunKeepsThePreviousOutputsAndALowOverlapIsWarned) {
  const fs::path dir = testing::ScratchDir("run_keeps");
  const fs::path out = dir / "out";
  const std::vector<std::string> outputs = {"anim.pc2", "metrics.json", "report.html",
                                            "run.json", "tracks.npz"};
  for (const std::string& name : outputs) testing::WriteText(out / name, "previous " + name);

  PipelineOptions options = QuickOptions(dir / "cache");
  Stages cancelled;
  EXPECT_THROW(RunPipeline(testing::SampleCapture(), SampleScan(), out, options,
                           cancelled.Callback("deform")),
               Cancelled);
  ASSERT_FALSE(cancelled.seen.empty());
  EXPECT_EQ(cancelled.seen.back(), "deform");
  EXPECT_EQ(testing::ListFolder(out), outputs);
  for (const std::string& name : outputs)
    EXPECT_EQ(testing::ReadFile(out / name), "previous " + name) << name;

  TriangleMesh scan = ReadTriangleMesh(SampleScan());
  scan.V.col(0).array() += 0.1;
  WriteMesh(dir / "moved.obj", scan);
  options.align.mode = AlignMode::kNone;
  const RunResult result = RunPipeline(testing::SampleCapture(), dir / "moved.obj", out, options);
  EXPECT_EQ(result.written, (std::vector<std::string>{"tracks.npz", "anim.pc2", "metrics.json",
                                                       "run.json", "report.html"}));
  EXPECT_EQ(testing::ListFolder(out), outputs);
  for (const std::string& name : outputs)
    EXPECT_NE(testing::ReadFile(out / name), "previous " + name) << name;
  // Measured: 0.379 for the scan 10 cm off; 0.937 where it belongs.
  EXPECT_LT(result.alignment.overlap, kLowAlignmentOverlap);
  const std::string run_json = testing::ReadFile(out / "run.json");
  EXPECT_NE(run_json.find("alignment: the aligned scan's silhouette overlap at frame 0 is 0.3"),
            std::string::npos);
  bool warned = false;
  for (const std::string& w : result.tracks.stats.warnings)
    warned = warned || w.find("below 0.75") != std::string::npos;
  EXPECT_TRUE(warned);
}

// The sample's ground truth has the scan's 3273 vertices; a scan with one more (an isolated
// vertex, as a converter that splits a vertex makes) cannot be compared with it. The run still
// succeeds, and says so among its warnings (stderr, run.json), with or without report.html.
TEST(RunPipeline, AGroundTruthOfAnotherScanIsWarned) {
  const fs::path dir = testing::ScratchDir("run_truth_mismatch");
  TriangleMesh scan = ReadTriangleMesh(SampleScan());
  scan.V.conservativeResize(scan.V.rows() + 1, Eigen::NoChange);
  scan.V.row(scan.V.rows() - 1) = scan.V.row(0);
  WriteMesh(dir / "split.obj", scan);
  for (const bool report : {true, false}) {
    PipelineOptions options = QuickOptions(dir / "cache");
    options.report = report;
    const RunResult result =
        RunPipeline(testing::SampleCapture(), dir / "split.obj", dir / "out", options);
    std::string warning;
    for (const std::string& w : result.tracks.stats.warnings)
      if (w.find("ground_truth/ not used") != std::string::npos) warning = w;
    EXPECT_EQ(warning, "ground_truth/ not used for this scan: " + (dir / "split.obj").string() +
                           ": 3274 vertices, but " +
                           (testing::SampleCapture() / "ground_truth" / "vertices.npy").string() +
                           " has 3273")
        << "report " << report;
    EXPECT_NE(testing::ReadFile(dir / "out" / "run.json").find("ground_truth/ not used"),
              std::string::npos);
  }
  // The scan the ground truth belongs to gives no such warning.
  const RunResult same =
      RunPipeline(testing::SampleCapture(), SampleScan(), dir / "out", QuickOptions(dir / "cache"));
  for (const std::string& w : same.tracks.stats.warnings)
    EXPECT_EQ(w.find("ground_truth/ not used"), std::string::npos) << w;
}

}  // namespace
}  // namespace meshcap
