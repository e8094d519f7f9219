// Two-dimensional transfer functions over data value v and gradient
// magnitude g, and fuzzy classification (docs/transfer-functions-2d.md).
//
// Gradient magnitude: g = |grad f| of the trilinear field in data units per
// mm of the volume's own frame (Volume.h), by central differences one voxel
// spacing apart along each axis (the gradient the shading uses, before it is
// taken to the world frame): it does not change with Scene::volumeToWorld.
//
// A 2D transfer function is a list of components, each with a membership
// m_i(v, g) in [0, 1], a colour c_i and a peak opacity o_i (per reference
// step, as in 1D):
//  - widgets (Kniss et al. 2002): a box (m = 1 on [v0, v1) x [g0, g1), else
//    0); a triangle with its apex at (v0, g = 0), half-width w g / gTop at
//    gradient g and a tent profile m = 1 - |v - v0| / (w g / gTop), cut to
//    [gMin, gMax); Levoy's iso-contour (Levoy 1988): m = 1 - |v - v0| /
//    (r g) where |v - v0| <= r g (r in mm), m = 1 at g = 0, v = v0;
//  - fuzzy classes (Barillot): m = mv(v) mg(g) with membership shapes
//    (step, ramp, trapezoid; mg = 1 when not given).
// They combine as
//    opacity  a = 1 - prod_i (1 - m_i o_i)          (fuzzy union: a + b - ab, iterated)
//    colour   C = sum_i m_i c_i / sum_i m_i          (convex combination, memberships normalised)
// (C = 0 where every membership is 0, where a is 0 too). One component
// alone gives exactly m o and c (the union of one term is the term; the
// weight m / m is 1), so a 2D function made of one value-only class equals
// the 1D function with the same keys.
//
// JSON: the 1D format (TransferFunction.h) with "widgets" and / or
// "classes" instead of "points"; scale, bias and normalized move value
// coordinates as in 1D (v -> v scale + bias) and gradient coordinates by
// |scale| (a gradient of data scaled by s is scaled by |s|; the bias does
// not move it), so normalized gradient coordinates are fractions of the
// value range per mm.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview {

// A membership shape over one variable x (value or gradient magnitude).
struct Membership {
  enum class Shape { All, Step, Ramp, Trapezoid };
  Shape shape = Shape::All;  // All: 1 everywhere
  // Step: 1 for x >= at (rising) or x < at (falling).
  // Ramp: 0 at or beyond `from`, 1 at or beyond `to`, linear between
  //       (from < to rises, from > to falls; from == to is a step).
  // Trapezoid: 0 below a, (x - a) / (b - a) on [a, b), 1 on [b, c), (d - x) /
  //       (d - c) on [c, d), 0 from d on (a == b, c == d: jumps,
  //       right-continuous).
  double at = 0.0;
  bool rising = true;
  double from = 0.0, to = 0.0;
  double corners[4] = {0.0, 0.0, 0.0, 0.0};

  double operator()(double x) const;
  // The x where the shape is not smooth (kinks and jumps).
  void breakpoints(std::vector<double>& out) const;
  // Largest membership over [lo, hi].
  double maxOver(double lo, double hi) const;
  // x -> x s + b (s != 0) applied to the shape's coordinates.
  Membership mapped(double s, double b) const;
  static Membership step(double at, bool rising = true);
  static Membership ramp(double from, double to);
  static Membership trapezoid(double a, double b, double c, double d);
};

struct Tf2dComponent {
  enum class Kind { Box, Triangle, Levoy, Class };
  Kind kind = Kind::Class;
  std::string name;  // classes: the tissue's name
  glm::dvec4 rgba{0.0};  // colour in [0, 1], peak opacity per reference step in [0, 1]
  // Box: value [v0, v1), gradient [g0, g1).
  double v0 = 0.0, v1 = 0.0;
  double g0 = 0.0, g1 = std::numeric_limits<double>::infinity();
  // Triangle: apex value v0, half-width halfWidth at gradient gradientTop,
  // cut to gradient [g0, g1). Levoy: apex v0, radius radiusMm (the
  // half-width at gradient g is radiusMm g).
  double halfWidth = 0.0, gradientTop = 1.0, radiusMm = 0.0;
  // Class: membership over value and over gradient magnitude.
  Membership value, gradient;

  double membership(double v, double g) const;
  // The half-width per unit gradient of a triangle or Levoy widget.
  double slope() const { return kind == Kind::Levoy ? radiusMm : halfWidth / gradientTop; }
  // Largest membership over values [lo, hi] and every gradient.
  double maxMembershipOverValues(double lo, double hi) const;
};

// The checks both kinds of transfer function make of their common fields:
// throws InputError naming `where` and the field when reference_step_mm is
// not finite and > 0, scale not finite and non-zero, or bias not finite.
void validateStepScaleBias(const std::string& where, double referenceStepMm, double scale, double bias);

class TransferFunction2D {
 public:
  std::string name;
  double referenceStepMm = 1.0;
  double scale = 1.0;
  double bias = 0.0;
  bool normalized = false;
  std::vector<Tf2dComponent> components;

  // Colour and opacity (per reference step) at data value v and gradient
  // magnitude g (data units per mm).
  glm::dvec4 evaluate(double v, double g) const;
  // Largest opacity over values [lo, hi] and every gradient (an upper
  // bound: for empty-space skipping).
  double maxOpacityOverValues(double lo, double hi) const;
  // Whether any component depends on the gradient magnitude.
  bool dependsOnGradient() const;

  // Where the function is not smooth, in resolved coordinates: value
  // levels, gradient levels, and the triangle / Levoy edges |v - v0| = k g
  // (pairs of apex v0 and slope k).
  struct Breaks {
    std::vector<double> values, gradients;
    std::vector<std::pair<double, double>> edges;
  };
  Breaks breaks() const;

  // A copy in data values (scale 1, bias 0, not normalized) for a volume
  // whose values span [lo, hi].
  TransferFunction2D resolved(double lo, double hi) const;
  // Throws InputError (with `where` and the field) when invalid.
  void validate(const std::string& where) const;

  // Colour and opacity on a grid of nv values over [vlo, vhi] (fastest) by
  // ng gradient magnitudes over [0, gmax] (for GPU lookup tables).
  std::vector<glm::vec4> sampleTable(double vlo, double vhi, int nv, double gmax, int ng) const;

  std::string toJsonText() const;
  static std::vector<std::string> presetNames();
  // Null when `name` is not a 2D preset.
  static std::shared_ptr<const TransferFunction2D> findPreset(const std::string& name);
};

// Membership combination (exposed for tests): the fuzzy union of the
// opacities m_i o_i and the convex combination of colours weighted by m_i.
glm::dvec4 combineFuzzy(const std::vector<double>& memberships, const std::vector<glm::dvec4>& rgba);

// The gradient magnitude bound over a volume (data units per mm): the norm
// of the per-axis largest |central difference| on the voxel grid (clamped
// at the border). No trilinear sample's central-difference gradient
// exceeds it: each component is a convex combination of grid ones.
struct Volume;
double gradientMagnitudeBound(const Volume& volume);
// Central-difference gradient magnitude of the trilinear field at a point
// of the volume frame (mm), as defined above.
double gradientMagnitudeAt(const Volume& volume, const glm::dvec3& pMm);

class TransferFunction;
struct RenderSettings;
// The methods that render 2D transfer functions: reference, cpu, raycast.
const char* transferFunction2DMethods();
// Throws SettingsError naming --tf when tf is 2D and `method` cannot render
// it (slices2d, slices3d, splat: supported false), or when the settings ask
// for what 2D functions do not have (iso mode, whose colour is a 1D
// lookup; pre-integration; anti-aliasing).
void checkTransferFunction2D(const TransferFunction& tf, const RenderSettings& settings, const std::string& method,
                             bool supported);

}  // namespace slitview
