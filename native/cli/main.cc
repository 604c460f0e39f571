// meshcap: the command-line front end of the pipeline (see README.md, "Command line").
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <stdexcept>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/interrupt.h"
#include "io/video_file.h"
#include "util/error.h"

int main(int argc, char** argv) {
  meshcap::QuietFFmpegLog();  // before any thread reads the environment
  CLI::App app{"MeshCap: marker-less multi-view capture that animates a static 3D scan"};
  app.set_version_flag("--version", MESHCAP_VERSION);
  app.require_subcommand(1);
  // In the pipeline's order.
  meshcap::cli::AddInfoCommand(app);
  meshcap::cli::AddCalibCommand(app);
  meshcap::cli::AddSilhouettesCommand(app);
  meshcap::cli::AddHullCommand(app);
  meshcap::cli::AddFlowCommand(app);
  meshcap::cli::AddTrackCommand(app);
  meshcap::cli::AddRunCommand(app);
  meshcap::cli::AddEvalCommand(app);
  meshcap::cli::AddReportCommand(app);
  // CLI11 answers a mistyped command with "A subcommand is required".
  const std::vector<CLI::App*> commands = app.get_subcommands({});
  if (argc > 1 && argv[1][0] != '-' &&
      std::none_of(commands.begin(), commands.end(),
                   [&](const CLI::App* command) { return command->check_name(argv[1]); })) {
    std::cerr << "meshcap: error: unknown command '" << argv[1] << "'; the commands:";
    for (size_t i = 0; i < commands.size(); ++i)
      std::cerr << (i ? ", " : " ") << commands[i]->get_name();
    std::cerr << " (meshcap COMMAND --help for each)\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; any bad argument is bad input, status 2 like the rest.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const meshcap::Cancelled& e) {
    meshcap::cli::PrintLine("meshcap: cancelled");
    return meshcap::cli::CancelledExitStatus();  // 130 for Ctrl-C, 143 for SIGTERM
  } catch (const std::invalid_argument& e) {
    // Not appended to "hull 100% ...", even by a worker thread still reporting.
    meshcap::cli::PrintLine("meshcap: error: " + meshcap::cli::FlagMessage(app, e.what()));
    return 2;
  } catch (const std::exception& e) {
    meshcap::cli::PrintLine(std::string("meshcap: failed: ") + e.what());
    return 1;
  }
  return 0;
}
