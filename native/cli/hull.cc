// meshcap hull CAPTURE --frame N -o hull.ply [--voxel 0.01]: the visual hull of one frame (its
// marching-cubes surface), with its volume, centroid and principal axes on stdout.
#include <iomanip>
#include <iostream>
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "io/capture.h"
#include "io/frame_reader.h"
#include "mesh/mesh_io.h"
#include "silhouette/silhouette.h"
#include "silhouette/visual_hull.h"
#include "util/error.h"
#include "util/progress.h"

namespace meshcap::cli {

namespace {

struct HullArgs {
  std::string capture;
  std::string out;
  int frame = 0;
  bool trim = false;
  bool quiet = false;
  VisualHullOptions options;
  SilhouetteOptions silhouettes;
};

void RunHull(const HullArgs& args) {
  const Capture capture = OpenCapture(args.capture, {.trim = args.trim});
  PrintLines("warning: ", capture.warnings);
  if (args.frame < 0 || args.frame >= capture.frame_count)
    ThrowInvalid("--frame ", args.frame, ": the capture has frames 0..", capture.frame_count - 1);
  // The output's name and folder are checked before the carve; Ctrl-C cancels it (interrupt.h), and the
  // surface is written complete or not at all.
  CheckMeshExtension(args.out);
  PrepareFolderOf(args.out);
  const ProgressCallback progress = CommandProgress(args.quiet);
  FrameReader reader(capture);
  SilhouetteExtractor extractor(capture, reader, args.silhouettes);
  const VisualHull hull = CarveVisualHull(extractor, args.frame, args.options, progress);
  EndProgressLine();
  PrintLines("warning: ", extractor.warnings());
  TriangleMesh mesh;
  mesh.V = hull.V;
  mesh.F = hull.F;
  WriteMesh(args.out, mesh, {.binary = true});
  std::cout << std::fixed << std::setprecision(4) << "wrote " << args.out << ": "
            << hull.V.rows() << " vertices, " << hull.F.rows() << " triangles\n"
            << "voxels:    " << hull.occupied << " of " << hull.voxel_size << " m ("
            << hull.dims.transpose() << " grid)\n"
            << "volume:    " << hull.volume << " m^3\n"
            << "centroid:  " << hull.centroid.transpose() << " m\n";
  for (int a = 0; a < 3; ++a)
    std::cout << "axis " << a << ":    " << hull.axes.col(a).transpose() << "  (stddev "
              << hull.axis_stddev[a] << " m)\n";
}

}  // namespace

void AddHullCommand(CLI::App& app) {
  auto args = std::make_shared<HullArgs>();
  CLI::App* command = app.add_subcommand("hull", "Carve the visual hull of one frame");
  command->add_option("capture", args->capture, "Capture folder")->required();
  command->add_option("--frame", args->frame, "Frame index")
      ->capture_default_str();
  command->add_option("-o,--out", args->out, "Surface to write (.ply, .obj, .off, .stl)")
      ->required();
  VisualHullOptions& o = args->options;
  AddFieldOption(command, "--voxel", o.voxel_size, "VisualHullOptions.voxel_size",
                 "Voxel edge, metres")
      ->capture_default_str();
  AddFieldOption(command, "--footprint", o.footprint, "VisualHullOptions.footprint",
                 "Voxel footprint in the silhouette test, 0..1")
      ->capture_default_str();
  AddFieldOption(command, "--slack", o.pixel_slack, "VisualHullOptions.pixel_slack",
                 "Pixel slack of the silhouette test")
      ->capture_default_str();
  AddFieldOption(command, "--max-misses", o.max_misses, "VisualHullOptions.max_misses",
                 "Cameras that may see a voxel outside their silhouette before it is carved "
                 "(default 0; 1 keeps limbs one view misses, with a larger hull)");
  AddFieldOption(command, "--smooth", o.surface_smoothing, "VisualHullOptions.surface_smoothing",
                 "Smoothing passes before marching cubes")
      ->capture_default_str();
  AddRecoveryOptions(command, args->silhouettes);
  command->add_flag("--trim", args->trim, "Trim cameras to the shortest instead of rejecting");
  command->add_flag("-q,--quiet", args->quiet, "No progress line");
  command->callback([args] { RunHull(*args); });
}

}  // namespace meshcap::cli
