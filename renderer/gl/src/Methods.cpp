// Renderers by name.
#include "slitview/gl/Methods.h"

#include "GlVolumeRenderer.h"
#include "slitview/renderer/CpuRenderer.h"
#include "slitview/renderer/Error.h"

namespace slitview::gl {

std::vector<std::string> rendererNames() { return {"reference", "cpu", "raycast", "slices2d", "slices3d", "splat"}; }

bool rendererNeedsGl(const std::string& name) { return name != "reference" && name != "cpu"; }

std::unique_ptr<Renderer> createRenderer(const std::string& name, GlContext* context) {
  if (name == "reference") return createReferenceRenderer();
  if (name == "cpu") return createCpuRenderer();
  bool known = false;
  for (const auto& n : rendererNames()) known = known || n == name;
  if (!known) {
    std::string list;
    for (const auto& n : rendererNames()) list += (list.empty() ? "" : ", ") + n;
    throw SettingsError(concat("unknown rendering method '", name, "' (known: ", list, ")"));
  }
  if (!context) throw SettingsError(concat("rendering method '", name, "' needs a GL context"));
  if (name == "raycast") return createRaycastRenderer(*context);
  if (name == "slices2d") return createSlices2dRenderer(*context);
  if (name == "slices3d") return createSlices3dRenderer(*context);
  return createSplatRenderer(*context);
}

}  // namespace slitview::gl
