// Transfer functions: evaluation, presets, JSON files.
#include "slitview/renderer/TransferFunction.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slitview/renderer/Error.h"
#include "TransferFunction2DJson.h"
#include "slitview/renderer/TransferFunction2D.h"

namespace slitview {

namespace {
// Opacity is capped just below 1 so that extinction stays finite.
constexpr double kMaxOpacity = 1.0 - 1e-9;
}  // namespace

double opacityToExtinction(double alpha, double referenceStepMm) {
  alpha = std::clamp(alpha, 0.0, kMaxOpacity);
  return -std::log1p(-alpha) / referenceStepMm;
}

double correctOpacity(double alpha, double stepMm, double referenceStepMm) {
  alpha = std::clamp(alpha, 0.0, 1.0);
  if (alpha >= 1.0) return 1.0;
  return 1.0 - std::pow(1.0 - alpha, stepMm / referenceStepMm);
}

glm::dvec4 TransferFunction::evaluate(double v) const {
  if (points.empty()) return glm::dvec4(0.0);
  if (v < keyValue(0)) return points.front().rgba;
  std::size_t n = points.size();
  if (v >= keyValue(n - 1)) return points.back().rgba;
  // First key strictly greater than v: right-continuous at duplicated keys.
  std::size_t hi = 1;
  while (hi < n && keyValue(hi) <= v) ++hi;
  std::size_t lo = hi - 1;
  double a = keyValue(lo), b = keyValue(hi);
  if (b <= a) return points[hi].rgba;
  double f = (v - a) / (b - a);
  return points[lo].rgba * (1.0 - f) + points[hi].rgba * f;
}

double TransferFunction::extinction(double v) const { return opacityToExtinction(evaluate(v).a, referenceStepMm); }

double TransferFunction::opacityForStep(double v, double stepMm) const {
  return correctOpacity(evaluate(v).a, stepMm, referenceStepMm);
}

double TransferFunction::maxOpacity(double lo, double hi) const {
  if (hi < lo) std::swap(lo, hi);
  if (twoD) return twoD->maxOpacityOverValues(lo, hi);
  double m = std::max(evaluate(lo).a, evaluate(hi).a);
  for (std::size_t i = 0; i < points.size(); ++i) {
    double k = keyValue(i);
    // Both sides of a jump count: a key inside [lo, hi] contributes its own opacity.
    if (k >= lo && k <= hi) m = std::max(m, points[i].rgba.a);
  }
  return m;
}

TransferFunction TransferFunction::resolved(double lo, double hi) const {
  TransferFunction t = *this;
  if (normalized) {
    t.scale = scale * (hi - lo);
    t.bias = lo + bias * (hi - lo);
    t.normalized = false;
  }
  if (twoD) t.twoD = std::make_shared<const TransferFunction2D>(twoD->resolved(lo, hi));
  return t;
}

void TransferFunction::validate(const std::string& where) const {
  if (twoD) twoD->validate(where);
  auto fail = [&](const std::string& field, const std::string& what) {
    throw InputError(concat(where, ": ", field, ": ", what));
  };
  validateStepScaleBias(where, referenceStepMm, scale, bias);
  if (points.empty()) fail("points", "needs at least one point");
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::string field = concat("points[", i, "]");
    if (!std::isfinite(points[i].value)) fail(field + ".value", "must be finite");
    for (int c = 0; c < 4; ++c) {
      double x = points[i].rgba[c];
      if (!std::isfinite(x)) fail(concat(field, ".rgba[", c, "]"), "must be finite (got NaN or infinity)");
      if (x < 0.0 || x > 1.0) fail(concat(field, ".rgba[", c, "]"), concat("must be in [0, 1], got ", x));
    }
    if (i > 0 && points[i].value < points[i - 1].value)
      fail(field + ".value", concat("keys out of order: ", points[i].value, " after ", points[i - 1].value,
                                    " (values must not decrease)"));
  }
}

namespace {

TransferFunction make(const std::string& name, std::vector<TfPoint> pts, bool normalized = false) {
  TransferFunction t;
  t.name = name;
  t.points = std::move(pts);
  t.referenceStepMm = 1.0;
  t.normalized = normalized;
  return t;
}

const std::map<std::string, TransferFunction>& presets() {
  static const std::map<std::string, TransferFunction> table = [] {
    std::map<std::string, TransferFunction> m;
    // CT, keyed in HU, opacity per 1 mm. Skin as a faint shell, bone bright.
    // The skin is the air/tissue partial-volume band (-600..0 HU), so only a
    // thin shell is opaque; soft tissue and brain (0..100 HU) stay clear.
    m["ct-skin-bone"] = make("ct-skin-bone", {
        {-1024, {0.0, 0.0, 0.0, 0.0}},
        {-600, {0.85, 0.55, 0.45, 0.0}},
        {-400, {0.90, 0.62, 0.52, 0.08}},
        {-150, {0.90, 0.62, 0.52, 0.08}},
        {0, {0.90, 0.62, 0.52, 0.0}},
        {250, {0.95, 0.85, 0.70, 0.0}},
        {400, {1.0, 0.95, 0.85, 0.3}},
        {1500, {1.0, 1.0, 0.95, 0.7}},
        {3100, {1.0, 1.0, 1.0, 0.7}},
    });
    m["ct-bone"] = make("ct-bone", {
        {150, {0.9, 0.8, 0.7, 0.0}},
        {350, {0.95, 0.88, 0.78, 0.15}},
        {1200, {1.0, 0.98, 0.92, 0.7}},
        {3100, {1.0, 1.0, 1.0, 0.7}},
    });
    // MR, keyed as fractions of the volume's range (scanner units differ).
    m["mr-brain"] = make("mr-brain", {
        {0.0, {0.0, 0.0, 0.0, 0.0}},
        {0.12, {0.3, 0.25, 0.5, 0.0}},
        {0.3, {0.85, 0.6, 0.5, 0.02}},
        {0.6, {1.0, 0.9, 0.8, 0.08}},
        {1.0, {1.0, 1.0, 1.0, 0.15}},
    }, true);
    m["grey-ramp"] = make("grey-ramp", {
        {0.0, {0.0, 0.0, 0.0, 0.0}},
        {1.0, {1.0, 1.0, 1.0, 0.05}},
    }, true);
    // The Shepp-Logan phantom (values 0..1): piecewise constant, one class
    // per tissue, so ray integrals are exact.
    m["phantom-steps"] = make("phantom-steps", {
        {0.0, {0.0, 0.0, 0.0, 0.0}},
        {0.05, {0.0, 0.0, 0.0, 0.0}},
        {0.05, {0.3, 0.5, 0.9, 0.01}},
        {0.25, {0.3, 0.5, 0.9, 0.01}},
        {0.25, {0.9, 0.6, 0.3, 0.04}},
        {0.5, {0.9, 0.6, 0.3, 0.04}},
        {0.5, {1.0, 1.0, 0.9, 0.08}},
        {1.0, {1.0, 1.0, 0.9, 0.08}},
    });
    return m;
  }();
  return table;
}

double number(const nlohmann::json& j, const std::string& where, const std::string& field) {
  if (!j.is_number()) throw InputError(concat(where, ": ", field, ": expected a number, got ", j.dump()));
  return j.get<double>();
}

}  // namespace

std::vector<std::string> TransferFunction::presetNames() {
  std::vector<std::string> names;
  for (const auto& [k, v] : presets()) names.push_back(k);
  for (const auto& n : TransferFunction2D::presetNames()) names.push_back(n);
  return names;
}

TransferFunction TransferFunction::preset(const std::string& name) {
  if (auto two = TransferFunction2D::findPreset(name)) return fromTwoD(two);
  auto it = presets().find(name);
  if (it == presets().end()) {
    std::string known;
    for (const auto& n : presetNames()) known += (known.empty() ? "" : ", ") + n;
    throw InputError(concat("unknown transfer function preset '", name, "' (known: ", known, ")"));
  }
  return it->second;
}

TransferFunction TransferFunction::fromJsonText(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Name the line, so that a NaN or a typo can be found.
    std::size_t pos = std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    std::size_t line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n');
    std::size_t start = text.rfind('\n', pos > 0 ? pos - 1 : 0);
    start = (start == std::string::npos || pos == 0) ? 0 : start + 1;
    std::size_t end = text.find('\n', pos);
    std::string lineText = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    lineText.erase(0, lineText.find_first_not_of(" \t"));
    throw InputError(concat(where, ":", line, ": not valid JSON near '", lineText,
                            "' (NaN and Infinity are not JSON numbers): ", e.what()));
  } catch (const nlohmann::json::exception& e) {
    // Well-formed but unrepresentable, e.g. a number that overflows a double
    // (found by tests/fuzz/fuzz_transfer_function; was an uncaught exception).
    throw InputError(concat(where, ": not a usable JSON document: ", e.what()));
  }
  if (!j.is_object()) throw InputError(concat(where, ": expected a JSON object"));
  if (j.contains("widgets") || j.contains("classes")) return fromTwoD(transferFunction2DFromJson(j, where));
  static const std::set<std::string> known = {"name", "reference_step_mm", "scale", "bias", "normalized", "points"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key()))
      throw InputError(concat(where, ": unknown key '", it.key(),
                              "' (known: name, reference_step_mm, scale, bias, normalized, points; a 2D function: "
                              "widgets, classes)"));
  TransferFunction t;
  if (j.contains("name") && !j["name"].is_string())  // j.value threw type_error (found by fuzz_transfer_function)
    throw InputError(concat(where, ": name: expected a string, got ", j["name"].dump()));
  t.name = j.value("name", std::string("custom"));
  if (j.contains("reference_step_mm")) t.referenceStepMm = number(j["reference_step_mm"], where, "reference_step_mm");
  else throw InputError(concat(where, ": reference_step_mm: missing (state the step the opacities are for, in mm)"));
  if (j.contains("scale")) t.scale = number(j["scale"], where, "scale");
  if (j.contains("bias")) t.bias = number(j["bias"], where, "bias");
  if (j.contains("normalized")) {
    if (!j["normalized"].is_boolean()) throw InputError(concat(where, ": normalized: expected true or false"));
    t.normalized = j["normalized"].get<bool>();
  }
  if (!j.contains("points") || !j["points"].is_array())
    throw InputError(concat(where, ": points: expected an array of {\"value\": v, \"rgba\": [r, g, b, a]}"));
  const auto& pts = j["points"];
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::string field = concat("points[", i, "]");
    const auto& p = pts[i];
    if (!p.is_object()) throw InputError(concat(where, ": ", field, ": expected an object"));
    for (auto it = p.begin(); it != p.end(); ++it)
      if (it.key() != "value" && it.key() != "rgba")
        throw InputError(concat(where, ": ", field, ": unknown key '", it.key(), "' (known: value, rgba)"));
    if (!p.contains("value")) throw InputError(concat(where, ": ", field, ".value: missing"));
    if (!p.contains("rgba") || !p["rgba"].is_array() || p["rgba"].size() != 4)
      throw InputError(concat(where, ": ", field, ".rgba: expected an array of 4 numbers"));
    TfPoint tp;
    tp.value = number(p["value"], where, field + ".value");
    for (int c = 0; c < 4; ++c) tp.rgba[c] = number(p["rgba"][c], where, concat(field, ".rgba[", c, "]"));
    t.points.push_back(tp);
  }
  t.validate(where);
  return t;
}

TransferFunction TransferFunction::fromJsonFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(concat(file.string(), ": cannot open transfer function file"));
  std::stringstream ss;
  ss << in.rdbuf();
  return fromJsonText(ss.str(), file.string());
}

TransferFunction TransferFunction::load(const std::string& presetOrFile) {
  if (presets().count(presetOrFile) || TransferFunction2D::findPreset(presetOrFile)) return preset(presetOrFile);
  std::filesystem::path p(presetOrFile);
  if (p.extension() == ".json" || std::filesystem::exists(p)) return fromJsonFile(p);
  return preset(presetOrFile);  // throws, listing the presets
}

std::string TransferFunction::toJsonText() const {
  if (twoD) return twoD->toJsonText();
  nlohmann::json j;
  j["name"] = name;
  j["reference_step_mm"] = referenceStepMm;
  j["scale"] = scale;
  j["bias"] = bias;
  j["normalized"] = normalized;
  j["points"] = nlohmann::json::array();
  for (const auto& p : points) j["points"].push_back({{"value", p.value}, {"rgba", {p.rgba.r, p.rgba.g, p.rgba.b, p.rgba.a}}});
  return j.dump(2);
}

TransferFunction TransferFunction::fromTwoD(std::shared_ptr<const TransferFunction2D> two) {
  TransferFunction t;
  t.name = two->name;
  t.referenceStepMm = two->referenceStepMm;
  t.points = {TfPoint{0.0, glm::dvec4(0.0)}};
  t.twoD = std::move(two);
  return t;
}

std::vector<glm::vec4> TransferFunction::sampleTable(double lo, double hi, int n) const {
  SV_CHECK(n >= 2, "table needs at least 2 entries, got ", n);
  std::vector<glm::vec4> table(n);
  for (int i = 0; i < n; ++i) table[i] = glm::vec4(evaluate(lo + (hi - lo) * i / (n - 1.0)));
  return table;
}

}  // namespace slitview
