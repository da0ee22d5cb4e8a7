#include "app/commands.h"

namespace crackscan::app {
void addSegmentCommand(CLI::App& app) { app.add_subcommand("segment", "(not implemented yet)"); }
}  // namespace crackscan::app
