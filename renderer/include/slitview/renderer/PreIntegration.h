// Pre-integrated transfer functions (Engel, Kraus and Ertl 2001), built
// with an O(n^2) incremental scheme in the spirit of Lum, Wilson and Ma
// 2004. GL-free: the cpu method reads the table directly, raycast uploads
// it as a 2D texture (docs/rendering.md, "Pre-integration", has the
// equations).
//
// A ray segment of length L mm whose reconstructed value runs linearly
// from sf (front) to sb (back) has, with extinction tau(v) and colour c(v)
// (TransferFunction.h's optical model):
//   optical depth  D = L * taubar(sf, sb),  taubar = (T(sb) - T(sf)) / (sb - sf),
//                  T(s) = integral of tau(v) dv  (taubar(s, s) = tau(s))
//   opacity        a = 1 - exp(-D)                  (exact for every L)
//   colour         C = integral_0^L c tau exp(-integral_0^t tau) dt
//                    = chat(sf, sb; L) * a,
// where chat, the colour per unit opacity, depends on L only through the
// attenuation inside the segment. The table holds, at n x n nodes
// (sf, sb) = (lo + i delta, lo + j delta), delta = (hi - lo) / (n - 1):
//   taubar(sf, sb)                  (per mm; exact for any L)
//   ehat = chat(sf, sb; L0) taubar  (the colour weighted by extinction, so
//                                    that bilinear interpolation between
//                                    nodes weights colours by extinction)
// for one segment length L0 (segmentMm, the render's step). A segment of
// another length L gets the exact opacity and chat from L0: exact at
// L = L0 and where colour is constant over [sf, sb], otherwise off by
// O((L - L0) taubar |dc|) (the self-attenuation's weighting of the
// colours); the renderers build the table for their step, so only the
// shorter segments at a ray's ends see it.
//
// Construction: for a fixed offset m = j - i != 0 every segment spans |m|
// cells of the value grid, each crossed over L0 / |m| mm. The cells'
// (colour, opacity) at that length are integrated once per (cell, m) by
// Gauss-Legendre quadrature on the transfer function's linear pieces
// (split at its keys, subdivided until a piece's optical depth at the
// longest cell length is <= 1); each node (i, i + m) is then the
// front-to-back composite of its |m| cells, computed for all i at once by
// a sliding window over the cells (block prefix / suffix composites), O(n)
// per m and O(n^2) in all. Node values are exact to the quadrature (about
// 1e-12) for a piecewise-linear transfer function; between nodes the
// lookup interpolates bilinearly.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "slitview/renderer/TransferFunction.h"

namespace slitview {

class PreIntegrationTable {
 public:
  PreIntegrationTable() = default;
  // resolved: keys in data values (TransferFunction::resolved); [lo, hi]
  // the value range the table spans (values outside read the edge nodes);
  // size >= 2 nodes per axis; segmentMm > 0, the length L0 above. Throws
  // SettingsError for invalid arguments.
  PreIntegrationTable(const TransferFunction& resolved, double lo, double hi, int size, double segmentMm);

  int size() const { return size_; }
  double lo() const { return lo_; }
  double hi() const { return hi_; }
  double segmentMm() const { return segmentMm_; }

  // Node (front i, back j): (taubar per mm, ehat rgb), at i * size + j.
  const std::vector<glm::vec4>& floatEntries() const { return floats_; }
  glm::dvec4 node(int front, int back) const { return nodes_[static_cast<std::size_t>(front) * size_ + back]; }

  // Premultiplied colour and opacity of a segment of lengthMm from value
  // front to value back (bilinear between nodes, in double).
  glm::dvec4 segment(double front, double back, double lengthMm) const;

 private:
  int size_ = 0;
  double lo_ = 0.0, hi_ = 1.0, segmentMm_ = 1.0;
  std::vector<glm::dvec4> nodes_;
  std::vector<glm::vec4> floats_;
};

}  // namespace slitview
