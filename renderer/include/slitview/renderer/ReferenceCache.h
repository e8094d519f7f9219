// The converged reference's images, computed once and kept on disk (for the
// bench: every error figure is against them; issue 11).
//
// A cache entry is keyed by a 128-bit hash of everything the reference's
// result depends on:
//  - the volume's dims, spacing, values and value range (not its patient-
//    frame origin, direction or names, which do not reach the renderer);
//  - the transfer function's points, reference step, scale, bias and
//    normalized flag (not its name);
//  - per view: its size, its matrix and pole rays where it has them, and its
//    rays (origin and direction) at nine pixel positions (corners, edge
//    midpoints, centre), so that views without a matrix count too; for a
//    plan, also its size, image count and column-to-view table;
//  - the scene's volume-to-world matrix;
//  - the settings the reference honours: mode, referenceFixedStep, then
//    referenceTolerance (converged) or stepMm and earlyTermination (fixed
//    step), shading, the light (when shading or iso), isoValue (iso), the
//    clip planes and the crop box. Settings of other methods do not change
//    the key;
//  - kReferenceCacheVersion, bumped whenever the reference's output changes.
// Any change in these gives another key, hence another file: an entry is
// never reused for other inputs (stale files are left in the folder). The
// file holds the images (float RGBA) and each render's stats; it is written
// to a temporary name and renamed, so concurrent writers cannot leave a
// torn file; a file that does not read back whole is recomputed.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "slitview/renderer/ImagePlan.h"
#include "slitview/renderer/Renderer.h"

namespace slitview {

inline constexpr const char* kReferenceCacheVersion = "slitview-reference-1 (converged G3/K7, fixed-step midpoint)";

struct ReferenceImages {
  std::vector<ImageRGBA> images;    // one per view (views) or per plan image (plan)
  std::vector<RenderStats> stats;   // per image (a plan: its stats, repeated); seconds are the original render's
  std::string key;                  // 32 hex digits
  std::filesystem::path file;       // the cache file
  bool fromCache = false;           // read from the file rather than rendered now
};

// The hex key for these inputs (see above).
std::string referenceCacheKey(const Volume& volume, const TransferFunction& tf, const std::vector<const View*>& views,
                              const Scene& scene, const RenderSettings& settings);
std::string referenceCacheKey(const Volume& volume, const TransferFunction& tf, const ImagePlan& plan,
                              const Scene& scene, const RenderSettings& settings);

// The reference (createReferenceRenderer) image of every view, read from
// cacheDir/reference-<key>.bin when present and whole, else rendered and
// stored there (cacheDir is created). Throws InputError when the folder or
// file cannot be written; SettingsError as the renderer does.
ReferenceImages cachedReferenceImages(const std::filesystem::path& cacheDir, std::shared_ptr<const Volume> volume,
                                      const TransferFunction& tf, const std::vector<const View*>& views,
                                      const Scene& scene, const RenderSettings& settings);
// The same for the images of a plan (Renderer::renderPlan).
ReferenceImages cachedReferencePlan(const std::filesystem::path& cacheDir, std::shared_ptr<const Volume> volume,
                                    const TransferFunction& tf, const ImagePlan& plan, const Scene& scene,
                                    const RenderSettings& settings);

}  // namespace slitview
