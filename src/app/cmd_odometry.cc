#include "app/commands.h"

namespace crackscan::app {
void addOdometryCommand(CLI::App& app) { app.add_subcommand("odometry", "(not implemented yet)"); }
}  // namespace crackscan::app
