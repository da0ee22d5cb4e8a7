#include "app/commands.h"

namespace crackscan::app {
void addInspectCommand(CLI::App& app) { app.add_subcommand("inspect", "(not implemented yet)"); }
void addConvertCommand(CLI::App& app) { app.add_subcommand("convert", "(not implemented yet)"); }
}  // namespace crackscan::app
