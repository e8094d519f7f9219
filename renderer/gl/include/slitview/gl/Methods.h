// Creating renderers by name: the CPU methods and the GL methods.
//
//   reference  CPU, double precision, the ground truth (no GL context needed)
//   cpu        CPU, float SIMD packet ray casting built for multiview frames (no GL context)
//   raycast    GL fragment-shader ray casting
//   slices2d   GL, axis-aligned 2D-texture slice stacks
//   slices3d   GL, 3D texture, view-aligned planes or spherical shells
//   splat      GL, Gaussian footprints, sorted back to front
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Renderer.h"

namespace slitview::gl {

std::vector<std::string> rendererNames();
bool rendererNeedsGl(const std::string& name);
// Throws SettingsError for an unknown name (listing the known ones) or when a
// GL method is asked for without a context. The context must outlive the renderer.
std::unique_ptr<Renderer> createRenderer(const std::string& name, GlContext* context);

}  // namespace slitview::gl
