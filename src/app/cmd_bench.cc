#include "app/commands.h"

namespace crackscan::app {
void addBenchCommand(CLI::App& app) { app.add_subcommand("bench", "(not implemented yet)"); }
}  // namespace crackscan::app
