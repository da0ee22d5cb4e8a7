#include "app/commands.h"

namespace crackscan::app {
void addCalibRefineCommands(CLI::App& calib) {}
}  // namespace crackscan::app
