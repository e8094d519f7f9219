// slitview simulate: placeholder until the simulator lands.
#include "Commands.h"
namespace slitview::app {
void addSimulateCommand(CLI::App&, Action&) {}
}  // namespace slitview::app
