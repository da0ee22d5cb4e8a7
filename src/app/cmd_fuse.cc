#include "app/commands.h"

namespace crackscan::app {
void addFuseCommand(CLI::App& app) { app.add_subcommand("fuse", "(not implemented yet)"); }
}  // namespace crackscan::app
