// slitview check-tearing: placeholder until the simulator lands.
#include "Commands.h"
namespace slitview::app {
void addCheckTearingCommand(CLI::App&, Action&) {}
}  // namespace slitview::app
