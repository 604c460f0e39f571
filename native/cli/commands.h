// One Add<Name>Command per subcommand of the `meshcap` program; main.cc wires them.
#pragma once

#include <CLI/CLI.hpp>

namespace meshcap::cli {

void AddInfoCommand(CLI::App& app);
void AddFlowCommand(CLI::App& app);  // flow, flow-eval
void AddTrackCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddRunCommand(CLI::App& app);
void AddCalibCommand(CLI::App& app);
void AddSilhouettesCommand(CLI::App& app);
void AddHullCommand(CLI::App& app);
void AddReportCommand(CLI::App& app);

}  // namespace meshcap::cli
