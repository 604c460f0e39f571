// meshcap: the command-line front end of the pipeline (see README.md, "Command line").
#include <CLI/CLI.hpp>
#include <array>
#include <iostream>
#include <stdexcept>

#include "cli/commands.h"
#include "util/error.h"

namespace {

// Subcommands of later stages, listed so `meshcap --help` shows the whole pipeline.
struct Planned {
  const char* name;
  const char* description;
};
// Every planned subcommand is built now; the list stays for later additions.
constexpr std::array<Planned, 0> kPlanned{};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"MeshCap: marker-less multi-view capture that animates a static 3D scan"};
  app.set_version_flag("--version", MESHCAP_VERSION);
  app.require_subcommand(1);
  meshcap::cli::AddInfoCommand(app);
  meshcap::cli::AddFlowCommand(app);
  meshcap::cli::AddTrackCommand(app);
  meshcap::cli::AddEvalCommand(app);
  meshcap::cli::AddRunCommand(app);
  meshcap::cli::AddCalibCommand(app);
  meshcap::cli::AddSilhouettesCommand(app);
  meshcap::cli::AddHullCommand(app);
  for (const Planned& planned : kPlanned) {
    CLI::App* command = app.add_subcommand(planned.name, std::string(planned.description) +
                                                             " (not in this build yet)");
    command->allow_extras();
    command->callback([name = planned.name] {
      throw meshcap::Error(std::string("'meshcap ") + name + "' is not in this build yet");
    });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const meshcap::Cancelled& e) {
    std::cerr << "meshcap: cancelled\n";
    return 130;
  } catch (const std::invalid_argument& e) {
    std::cerr << "meshcap: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "meshcap: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
