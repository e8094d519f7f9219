// 1D transfer functions: piecewise linear colour and opacity keyed in data
// values (HU for CT).
//
// Optical model (DESIGN.md, Rendering): opacity alpha is stated for a
// reference step of referenceStepMm; the extinction coefficient is
// tau = -ln(1 - alpha) / referenceStepMm (per mm), and a step of length s
// has opacity 1 - (1 - alpha)^(s / reference). Colour is the emitted
// colour C; emission density is tau C.
//
// Keys must be non-decreasing; two keys at the same value make a jump (the
// function is right-continuous there), which gives piecewise-constant
// functions for exact oracles. Outside the keys the end values hold.
// scale and bias map the keys: a key at value v applies at v * scale + bias.
//
// JSON format (docs/transfer-functions.md):
//   { "name": "ct-bone", "reference_step_mm": 1.0, "scale": 1, "bias": 0,
//     "normalized": false,
//     "points": [ { "value": 300, "rgba": [1, 0.9, 0.8, 0.0] }, ... ] }
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace slitview {

class TransferFunction2D;

struct TfPoint {
  double value = 0.0;
  glm::dvec4 rgba{0.0};  // colour in [0,1], opacity per reference step in [0,1]
};

class TransferFunction {
 public:
  std::string name;
  std::vector<TfPoint> points;   // non-decreasing value
  double referenceStepMm = 1.0;
  double scale = 1.0;
  double bias = 0.0;
  // Keys are fractions of the volume's value range (0 = min, 1 = max);
  // resolved() turns them into data values.
  bool normalized = false;
  // Set for a transfer function over value and gradient magnitude
  // (TransferFunction2D.h; JSON with "widgets" / "classes"): the methods
  // that support it classify through it; points then hold one transparent
  // key. Null for a 1D function.
  std::shared_ptr<const TransferFunction2D> twoD;
  bool isTwoD() const { return twoD != nullptr; }

  // Colour and opacity (per reference step) at data value v.
  glm::dvec4 evaluate(double v) const;
  // Extinction per mm at data value v.
  double extinction(double v) const;
  // Opacity for a step of stepMm (opacity correction).
  double opacityForStep(double v, double stepMm) const;
  // Largest opacity over the data interval [lo, hi] (for empty-space
  // skipping); for a 2D function, over [lo, hi] and every gradient.
  double maxOpacity(double lo, double hi) const;
  // Data value of key i after scale and bias.
  double keyValue(std::size_t i) const { return points[i].value * scale + bias; }

  // A copy with keys in data values: for a normalized function, scale and
  // bias become (hi - lo) and lo; otherwise unchanged.
  TransferFunction resolved(double lo, double hi) const;

  // Throws InputError (with `where` and the field) when the function is invalid.
  void validate(const std::string& where) const;

  static std::vector<std::string> presetNames();
  // Throws InputError for an unknown name, listing the known ones.
  static TransferFunction preset(const std::string& name);
  static TransferFunction fromJsonFile(const std::filesystem::path& file);
  static TransferFunction fromJsonText(const std::string& text, const std::string& where);
  // A preset name or a JSON file.
  static TransferFunction load(const std::string& presetOrFile);
  std::string toJsonText() const;
  // The 1D face of a 2D function: its name and reference step, one
  // transparent key, and twoD set.
  static TransferFunction fromTwoD(std::shared_ptr<const TransferFunction2D> two);

  // Sample into n RGBA entries spanning [lo, hi] (for GPU lookup tables).
  std::vector<glm::vec4> sampleTable(double lo, double hi, int n) const;
};

// Convert a per-reference-step opacity to extinction per mm.
double opacityToExtinction(double alpha, double referenceStepMm);
// Opacity correction: alpha for a step of stepMm given alpha per referenceStepMm.
double correctOpacity(double alpha, double stepMm, double referenceStepMm);

}  // namespace slitview
