#include "app/commands.h"

namespace crackscan::app {
void addSimulateCommand(CLI::App& app) { app.add_subcommand("simulate", "(not implemented yet)"); }
void addDemoCommand(CLI::App& app) { app.add_subcommand("demo", "(not implemented yet)"); }
}  // namespace crackscan::app
