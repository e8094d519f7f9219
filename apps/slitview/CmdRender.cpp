// slitview render: placeholder until the renderer issue lands.
#include "Commands.h"

namespace slitview::app {
void addRenderCommand(CLI::App&, Action&) {}
}  // namespace slitview::app
