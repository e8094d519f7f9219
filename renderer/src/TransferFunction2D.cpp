// 2D transfer functions and fuzzy classification (TransferFunction2D.h):
// memberships, widgets, the fuzzy combination, presets, JSON.
#include "slitview/renderer/TransferFunction2D.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "TransferFunction2DJson.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/Renderer.h"
#include "slitview/renderer/TransferFunction.h"
#include "slitview/renderer/Volume.h"

namespace slitview {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kMaxComponents = 64;
}  // namespace

// ---------------------------------------------------------------------------
// Memberships.

double Membership::operator()(double x) const {
  switch (shape) {
    case Shape::All: return 1.0;
    case Shape::Step: return (x >= at) == rising ? 1.0 : 0.0;
    case Shape::Ramp: {
      if (from == to) return x >= to ? 1.0 : 0.0;
      if (from < to) {
        if (x <= from) return 0.0;
        if (x >= to) return 1.0;
        return (x - from) / (to - from);
      }
      if (x >= from) return 0.0;
      if (x <= to) return 1.0;
      return (from - x) / (from - to);
    }
    case Shape::Trapezoid: {
      const double a = corners[0], b = corners[1], c = corners[2], d = corners[3];
      if (x < a) return 0.0;
      if (x < b) return (x - a) / (b - a);
      if (x < c) return 1.0;
      if (x < d) return (d - x) / (d - c);
      return 0.0;
    }
  }
  return 0.0;
}

void Membership::breakpoints(std::vector<double>& out) const {
  switch (shape) {
    case Shape::All: break;
    case Shape::Step: out.push_back(at); break;
    case Shape::Ramp: out.push_back(from), out.push_back(to); break;
    case Shape::Trapezoid: out.insert(out.end(), corners, corners + 4); break;
  }
}

double Membership::maxOver(double lo, double hi) const {
  if (hi < lo) std::swap(lo, hi);
  // Piecewise linear: the largest value is at an end or at a breakpoint
  // (either side of a jump).
  double m = std::max((*this)(lo), (*this)(hi));
  std::vector<double> b;
  breakpoints(b);
  for (double x : b)
    if (x >= lo && x <= hi) m = std::max({m, (*this)(x), x > lo ? (*this)(std::nextafter(x, -kInf)) : 0.0});
  if (std::isinf(hi) && !b.empty()) m = std::max(m, (*this)(*std::max_element(b.begin(), b.end()) + 1.0));
  return m;
}

Membership Membership::mapped(double s, double b) const {
  Membership m = *this;
  auto f = [&](double x) { return x * s + b; };
  m.at = f(at);
  m.from = f(from);
  m.to = f(to);
  for (int i = 0; i < 4; ++i) m.corners[i] = f(corners[i]);
  if (s < 0.0) {
    m.rising = !rising;
    std::reverse(m.corners, m.corners + 4);
  }
  return m;
}

Membership Membership::step(double at, bool rising) {
  Membership m;
  m.shape = Shape::Step;
  m.at = at;
  m.rising = rising;
  return m;
}

Membership Membership::ramp(double from, double to) {
  Membership m;
  m.shape = Shape::Ramp;
  m.from = from;
  m.to = to;
  return m;
}

Membership Membership::trapezoid(double a, double b, double c, double d) {
  Membership m;
  m.shape = Shape::Trapezoid;
  m.corners[0] = a, m.corners[1] = b, m.corners[2] = c, m.corners[3] = d;
  return m;
}

// ---------------------------------------------------------------------------
// Components.

double Tf2dComponent::membership(double v, double g) const {
  switch (kind) {
    case Kind::Box: return (v >= v0 && v < v1 && g >= g0 && g < g1) ? 1.0 : 0.0;
    case Kind::Triangle:
    case Kind::Levoy: {
      if (kind == Kind::Triangle && !(g >= g0 && g < g1)) return 0.0;
      const double hw = slope() * g;
      const double dv = std::abs(v - v0);
      if (!(hw > 0.0)) return dv == 0.0 ? 1.0 : 0.0;
      return dv <= hw ? 1.0 - dv / hw : 0.0;
    }
    case Kind::Class: return value(v) * gradient(g);
  }
  return 0.0;
}

double Tf2dComponent::maxMembershipOverValues(double lo, double hi) const {
  if (hi < lo) std::swap(lo, hi);
  switch (kind) {
    case Kind::Box: return (hi >= v0 && lo < v1 && g0 < g1) ? 1.0 : 0.0;
    case Kind::Triangle:
    case Kind::Levoy: {
      const double gTop = kind == Kind::Triangle ? g1 : kInf;
      if (kind == Kind::Triangle && !(g0 < g1)) return 0.0;
      const double d = v0 < lo ? lo - v0 : (v0 > hi ? v0 - hi : 0.0);
      if (d == 0.0) return 1.0;
      const double hwMax = slope() * gTop;  // the supremum over g < gTop
      if (std::isinf(hwMax)) return 1.0;
      return d < hwMax ? 1.0 - d / hwMax : 0.0;
    }
    case Kind::Class: return value.maxOver(lo, hi) * gradient.maxOver(0.0, kInf);
  }
  return 1.0;
}

// ---------------------------------------------------------------------------
// The function.

glm::dvec4 combineFuzzy(const std::vector<double>& memberships, const std::vector<glm::dvec4>& rgba) {
  SV_CHECK(memberships.size() == rgba.size(), "combineFuzzy: ", memberships.size(), " memberships, ", rgba.size(),
           " colours");
  double sum = 0.0, alpha = 0.0;
  for (std::size_t i = 0; i < memberships.size(); ++i) {
    const double m = memberships[i];
    if (!(m > 0.0)) continue;
    sum += m;
    const double a = m * rgba[i].a;
    alpha = alpha + a - alpha * a;  // fuzzy union (algebraic sum)
  }
  glm::dvec3 colour(0.0);
  if (sum > 0.0)
    for (std::size_t i = 0; i < memberships.size(); ++i)
      if (memberships[i] > 0.0) colour += (memberships[i] / sum) * glm::dvec3(rgba[i]);
  return glm::dvec4(colour, alpha);
}

glm::dvec4 TransferFunction2D::evaluate(double v, double g) const {
  std::array<double, kMaxComponents> m{};
  const std::size_t n = std::min(components.size(), kMaxComponents);
  double sum = 0.0, alpha = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = components[i].membership(v, g);
    if (!(m[i] > 0.0)) continue;
    sum += m[i];
    const double a = m[i] * components[i].rgba.a;
    alpha = alpha + a - alpha * a;
  }
  glm::dvec3 colour(0.0);
  if (sum > 0.0)
    for (std::size_t i = 0; i < n; ++i)
      if (m[i] > 0.0) colour += (m[i] / sum) * glm::dvec3(components[i].rgba);
  return glm::dvec4(colour, alpha);
}

double TransferFunction2D::maxOpacityOverValues(double lo, double hi) const {
  // The union is increasing in every term: its value at the terms' upper
  // bounds bounds it.
  double alpha = 0.0;
  for (const auto& c : components) {
    const double a = c.maxMembershipOverValues(lo, hi) * c.rgba.a;
    alpha = alpha + a - alpha * a;
  }
  return alpha;
}

bool TransferFunction2D::dependsOnGradient() const {
  for (const auto& c : components) {
    if (c.kind == Tf2dComponent::Kind::Triangle || c.kind == Tf2dComponent::Kind::Levoy) return true;
    if (c.kind == Tf2dComponent::Kind::Box && (c.g0 > 0.0 || std::isfinite(c.g1))) return true;
    if (c.kind == Tf2dComponent::Kind::Class && c.gradient.shape != Membership::Shape::All) return true;
  }
  return false;
}

TransferFunction2D::Breaks TransferFunction2D::breaks() const {
  Breaks b;
  for (const auto& c : components) {
    switch (c.kind) {
      case Tf2dComponent::Kind::Box:
        b.values.push_back(c.v0), b.values.push_back(c.v1);
        b.gradients.push_back(c.g0), b.gradients.push_back(c.g1);
        break;
      case Tf2dComponent::Kind::Triangle:
        b.gradients.push_back(c.g0), b.gradients.push_back(c.g1);
        [[fallthrough]];
      case Tf2dComponent::Kind::Levoy:
        b.values.push_back(c.v0);
        b.edges.emplace_back(c.v0, c.slope());
        break;
      case Tf2dComponent::Kind::Class:
        c.value.breakpoints(b.values);
        c.gradient.breakpoints(b.gradients);
        break;
    }
  }
  auto tidy = [](std::vector<double>& x, bool positive) {
    x.erase(std::remove_if(x.begin(), x.end(), [&](double y) { return !std::isfinite(y) || (positive && !(y > 0.0)); }),
            x.end());
    std::sort(x.begin(), x.end());
    x.erase(std::unique(x.begin(), x.end()), x.end());
  };
  tidy(b.values, false);
  tidy(b.gradients, true);
  std::sort(b.edges.begin(), b.edges.end());
  b.edges.erase(std::unique(b.edges.begin(), b.edges.end()), b.edges.end());
  return b;
}

TransferFunction2D TransferFunction2D::resolved(double lo, double hi) const {
  TransferFunction2D t = *this;
  double s = scale, b = bias;
  if (normalized) {
    s = scale * (hi - lo);
    b = lo + bias * (hi - lo);
  }
  const double gs = std::abs(s);
  for (auto& c : t.components) {
    double a = c.v0 * s + b, e = c.v1 * s + b;
    if (c.kind == Tf2dComponent::Kind::Box) {
      c.v0 = std::min(a, e);
      c.v1 = std::max(a, e);
    } else {
      c.v0 = a;
    }
    c.g0 *= gs;
    c.g1 *= gs;
    // Triangle: half-width and gradientTop scale alike (their ratio, mm,
    // is unchanged); Levoy's radius is in mm.
    c.halfWidth *= gs;
    c.gradientTop *= gs;
    if (c.kind == Tf2dComponent::Kind::Triangle && !(c.gradientTop > 0.0)) c.halfWidth = 0.0, c.gradientTop = 1.0;
    c.value = c.value.mapped(s, b);
    if (c.gradient.shape != Membership::Shape::All && gs > 0.0) c.gradient = c.gradient.mapped(gs, 0.0);
  }
  t.scale = 1.0;
  t.bias = 0.0;
  t.normalized = false;
  return t;
}

namespace {

void checkMembership(const Membership& m, const std::string& where, const std::string& field) {
  auto fail = [&](const std::string& sub, const std::string& what) {
    throw InputError(concat(where, ": ", field, sub, ": ", what));
  };
  switch (m.shape) {
    case Membership::Shape::All: break;
    case Membership::Shape::Step:
      if (!std::isfinite(m.at)) fail(".at", "must be finite");
      break;
    case Membership::Shape::Ramp:
      if (!std::isfinite(m.from)) fail(".from", "must be finite");
      if (!std::isfinite(m.to)) fail(".to", "must be finite");
      break;
    case Membership::Shape::Trapezoid:
      for (int i = 0; i < 4; ++i) {
        if (!std::isfinite(m.corners[i])) fail(concat(".corners[", i, "]"), "must be finite");
        if (i > 0 && m.corners[i] < m.corners[i - 1])
          fail(concat(".corners[", i, "]"), concat("corners out of order: ", m.corners[i], " after ",
                                                     m.corners[i - 1], " (a <= b <= c <= d)"));
      }
      break;
  }
}

}  // namespace

void validateStepScaleBias(const std::string& where, double referenceStepMm, double scale, double bias) {
  auto fail = [&](const std::string& field, const std::string& what) {
    throw InputError(concat(where, ": ", field, ": ", what));
  };
  if (!std::isfinite(referenceStepMm) || referenceStepMm <= 0)
    fail("reference_step_mm", concat("must be a finite number > 0, got ", referenceStepMm));
  if (!std::isfinite(scale) || scale == 0) fail("scale", concat("must be finite and non-zero, got ", scale));
  if (!std::isfinite(bias)) fail("bias", "must be finite");
}

void TransferFunction2D::validate(const std::string& where) const {
  auto fail = [&](const std::string& field, const std::string& what) {
    throw InputError(concat(where, ": ", field, ": ", what));
  };
  validateStepScaleBias(where, referenceStepMm, scale, bias);
  if (components.empty()) fail("widgets", "a 2D transfer function needs at least one widget or class");
  if (components.size() > kMaxComponents)
    fail("widgets", concat(components.size(), " widgets and classes: at most ", kMaxComponents));
  std::size_t wi = 0, ci = 0;
  for (const auto& c : components) {
    const bool isClass = c.kind == Tf2dComponent::Kind::Class;
    const std::string f = isClass ? concat("classes[", ci++, "]") : concat("widgets[", wi++, "]");
    for (int k = 0; k < 4; ++k) {
      const double x = c.rgba[k];
      if (!std::isfinite(x)) fail(concat(f, ".rgba[", k, "]"), "must be finite (got NaN or infinity)");
      if (x < 0.0 || x > 1.0) fail(concat(f, ".rgba[", k, "]"), concat("must be in [0, 1], got ", x));
    }
    if (isClass) {
      if (c.value.shape == Membership::Shape::All) fail(f + ".value", "missing (a membership over the value)");
      checkMembership(c.value, where, f + ".value");
      checkMembership(c.gradient, where, f + ".gradient");
      continue;
    }
    if (!std::isfinite(c.v0)) fail(f + ".value", "must be finite");
    if (c.kind != Tf2dComponent::Kind::Levoy) {
      if (!std::isfinite(c.g0) || c.g0 < 0.0) fail(f + ".gradient_min", concat("must be finite and >= 0, got ", c.g0));
      if (!(c.g1 > c.g0)) fail(f + ".gradient_max", concat("must be > gradient_min (", c.g0, "), got ", c.g1));
    }
    switch (c.kind) {
      case Tf2dComponent::Kind::Box:
        if (!std::isfinite(c.v1) || !(c.v1 > c.v0))
          fail(f + ".value", concat("expected [v0, v1] with v0 < v1, got [", c.v0, ", ", c.v1, "]"));
        break;
      case Tf2dComponent::Kind::Triangle:
        if (!std::isfinite(c.halfWidth) || !(c.halfWidth > 0.0))
          fail(f + ".half_width", concat("must be finite and > 0, got ", c.halfWidth));
        if (!std::isfinite(c.gradientTop) || !(c.gradientTop > 0.0))
          fail(f + ".gradient_top", concat("must be finite and > 0, got ", c.gradientTop));
        break;
      case Tf2dComponent::Kind::Levoy:
        if (!std::isfinite(c.radiusMm) || !(c.radiusMm > 0.0))
          fail(f + ".radius_mm", concat("must be finite and > 0, got ", c.radiusMm));
        break;
      case Tf2dComponent::Kind::Class: break;
    }
  }
}

std::vector<glm::vec4> TransferFunction2D::sampleTable(double vlo, double vhi, int nv, double gmax, int ng) const {
  SV_CHECK(nv >= 2 && ng >= 2, "2D table needs at least 2 x 2 entries, got ", nv, " x ", ng);
  std::vector<glm::vec4> t(static_cast<std::size_t>(nv) * ng);
  for (int j = 0; j < ng; ++j) {
    const double g = gmax * j / (ng - 1.0);
    for (int i = 0; i < nv; ++i)
      t[static_cast<std::size_t>(j) * nv + i] = glm::vec4(evaluate(vlo + (vhi - vlo) * i / (nv - 1.0), g));
  }
  return t;
}

// ---------------------------------------------------------------------------
// JSON.

namespace {

using nlohmann::json;

double number(const json& j, const std::string& where, const std::string& field) {
  if (!j.is_number()) throw InputError(concat(where, ": ", field, ": expected a number, got ", j.dump()));
  return j.get<double>();
}

void onlyKeys(const json& j, const std::set<std::string>& known, const std::string& where, const std::string& field) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(concat(where, ": ", field, ": unknown key '", it.key(), "' (known: ", list, ")"));
    }
}

glm::dvec4 rgbaOf(const json& j, const std::string& where, const std::string& field) {
  if (!j.contains("rgba") || !j["rgba"].is_array() || j["rgba"].size() != 4)
    throw InputError(concat(where, ": ", field, ".rgba: expected an array of 4 numbers"));
  glm::dvec4 c;
  for (int k = 0; k < 4; ++k) c[k] = number(j["rgba"][k], where, concat(field, ".rgba[", k, "]"));
  return c;
}

Membership membershipOf(const json& j, const std::string& where, const std::string& field) {
  if (!j.is_object())
    throw InputError(concat(where, ": ", field, ": expected an object such as {\"shape\": \"ramp\", \"from\": a, "
                                                "\"to\": b}"));
  if (!j.contains("shape") || !j["shape"].is_string())
    throw InputError(concat(where, ": ", field, ".shape: expected \"step\", \"ramp\" or \"trapezoid\""));
  const std::string shape = j["shape"].get<std::string>();
  auto need = [&](const char* key) -> const json& {
    if (!j.contains(key)) throw InputError(concat(where, ": ", field, ".", key, ": missing (", shape, ")"));
    return j[key];
  };
  if (shape == "step") {
    onlyKeys(j, {"shape", "at", "direction"}, where, field);
    bool rising = true;
    if (j.contains("direction")) {
      const json& d = j["direction"];
      if (!d.is_string() || (d.get<std::string>() != "up" && d.get<std::string>() != "down"))
        throw InputError(concat(where, ": ", field, ".direction: expected \"up\" or \"down\", got ", d.dump()));
      rising = d.get<std::string>() == "up";
    }
    return Membership::step(number(need("at"), where, field + ".at"), rising);
  }
  if (shape == "ramp") {
    onlyKeys(j, {"shape", "from", "to"}, where, field);
    return Membership::ramp(number(need("from"), where, field + ".from"), number(need("to"), where, field + ".to"));
  }
  if (shape == "trapezoid") {
    onlyKeys(j, {"shape", "corners"}, where, field);
    const json& c = need("corners");
    if (!c.is_array() || c.size() != 4)
      throw InputError(concat(where, ": ", field, ".corners: expected an array of 4 numbers [a, b, c, d]"));
    double x[4];
    for (int i = 0; i < 4; ++i) x[i] = number(c[i], where, concat(field, ".corners[", i, "]"));
    return Membership::trapezoid(x[0], x[1], x[2], x[3]);
  }
  throw InputError(concat(where, ": ", field, ".shape: unknown shape '", shape, "' (known: step, ramp, trapezoid)"));
}

Tf2dComponent widgetOf(const json& w, const std::string& where, const std::string& field) {
  if (!w.is_object()) throw InputError(concat(where, ": ", field, ": expected an object"));
  if (!w.contains("type") || !w["type"].is_string())
    throw InputError(concat(where, ": ", field, ".type: expected \"box\", \"triangle\" or \"levoy\""));
  const std::string type = w["type"].get<std::string>();
  Tf2dComponent c;
  auto need = [&](const char* key) -> const json& {
    if (!w.contains(key)) throw InputError(concat(where, ": ", field, ".", key, ": missing (", type, ")"));
    return w[key];
  };
  auto gradientRange = [&] {
    if (w.contains("gradient_min")) c.g0 = number(w["gradient_min"], where, field + ".gradient_min");
    if (w.contains("gradient_max")) c.g1 = number(w["gradient_max"], where, field + ".gradient_max");
  };
  if (type == "box") {
    onlyKeys(w, {"type", "name", "value", "gradient_min", "gradient_max", "rgba"}, where, field);
    c.kind = Tf2dComponent::Kind::Box;
    const json& v = need("value");
    if (!v.is_array() || v.size() != 2)
      throw InputError(concat(where, ": ", field, ".value: expected [v0, v1] (the box's value range)"));
    c.v0 = number(v[0], where, field + ".value[0]");
    c.v1 = number(v[1], where, field + ".value[1]");
    gradientRange();
  } else if (type == "triangle") {
    onlyKeys(w, {"type", "name", "value", "half_width", "gradient_top", "gradient_min", "gradient_max", "rgba"}, where,
             field);
    c.kind = Tf2dComponent::Kind::Triangle;
    c.v0 = number(need("value"), where, field + ".value");
    c.halfWidth = number(need("half_width"), where, field + ".half_width");
    c.gradientTop = number(need("gradient_top"), where, field + ".gradient_top");
    gradientRange();
  } else if (type == "levoy") {
    onlyKeys(w, {"type", "name", "value", "radius_mm", "rgba"}, where, field);
    c.kind = Tf2dComponent::Kind::Levoy;
    c.v0 = number(need("value"), where, field + ".value");
    c.radiusMm = number(need("radius_mm"), where, field + ".radius_mm");
  } else {
    throw InputError(concat(where, ": ", field, ".type: unknown widget '", type, "' (known: box, triangle, levoy)"));
  }
  if (w.contains("name")) {
    if (!w["name"].is_string()) throw InputError(concat(where, ": ", field, ".name: expected a string"));
    c.name = w["name"].get<std::string>();
  }
  c.rgba = rgbaOf(w, where, field);
  return c;
}

Tf2dComponent classOf(const json& k, const std::string& where, const std::string& field) {
  if (!k.is_object()) throw InputError(concat(where, ": ", field, ": expected an object"));
  onlyKeys(k, {"name", "rgba", "value", "gradient"}, where, field);
  Tf2dComponent c;
  c.kind = Tf2dComponent::Kind::Class;
  if (k.contains("name")) {
    if (!k["name"].is_string()) throw InputError(concat(where, ": ", field, ".name: expected a string"));
    c.name = k["name"].get<std::string>();
  }
  if (!k.contains("value")) throw InputError(concat(where, ": ", field, ".value: missing (a membership over the value)"));
  c.value = membershipOf(k["value"], where, field + ".value");
  if (k.contains("gradient")) c.gradient = membershipOf(k["gradient"], where, field + ".gradient");
  c.rgba = rgbaOf(k, where, field);
  return c;
}

json membershipJson(const Membership& m) {
  switch (m.shape) {
    case Membership::Shape::All: return json();
    case Membership::Shape::Step: return {{"shape", "step"}, {"at", m.at}, {"direction", m.rising ? "up" : "down"}};
    case Membership::Shape::Ramp: return {{"shape", "ramp"}, {"from", m.from}, {"to", m.to}};
    case Membership::Shape::Trapezoid:
      return {{"shape", "trapezoid"}, {"corners", {m.corners[0], m.corners[1], m.corners[2], m.corners[3]}}};
  }
  return json();
}

}  // namespace

std::shared_ptr<const TransferFunction2D> transferFunction2DFromJson(const json& j, const std::string& where) {
  if (j.contains("points"))
    throw InputError(concat(where, ": points: a 2D transfer function (widgets, classes) has no 1D points; write "
                                   "value-only parts as classes or box widgets"));
  onlyKeys(j, {"name", "reference_step_mm", "scale", "bias", "normalized", "widgets", "classes"}, where, "top level");
  auto t = std::make_shared<TransferFunction2D>();
  if (j.contains("name") && !j["name"].is_string())
    throw InputError(concat(where, ": name: expected a string, got ", j["name"].dump()));
  t->name = j.value("name", std::string("custom-2d"));
  if (!j.contains("reference_step_mm"))
    throw InputError(concat(where, ": reference_step_mm: missing (state the step the opacities are for, in mm)"));
  t->referenceStepMm = number(j["reference_step_mm"], where, "reference_step_mm");
  if (j.contains("scale")) t->scale = number(j["scale"], where, "scale");
  if (j.contains("bias")) t->bias = number(j["bias"], where, "bias");
  if (j.contains("normalized")) {
    if (!j["normalized"].is_boolean()) throw InputError(concat(where, ": normalized: expected true or false"));
    t->normalized = j["normalized"].get<bool>();
  }
  for (const char* list : {"widgets", "classes"}) {
    if (!j.contains(list)) continue;
    const json& a = j[list];
    if (!a.is_array()) throw InputError(concat(where, ": ", list, ": expected an array"));
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string field = concat(list, "[", i, "]");
      t->components.push_back(std::string(list) == "widgets" ? widgetOf(a[i], where, field) : classOf(a[i], where, field));
      if (t->components.size() > kMaxComponents)
        throw InputError(concat(where, ": ", field, ": more than ", kMaxComponents, " widgets and classes"));
    }
  }
  t->validate(where);
  return t;
}

std::string TransferFunction2D::toJsonText() const {
  json j;
  j["name"] = name;
  j["reference_step_mm"] = referenceStepMm;
  j["scale"] = scale;
  j["bias"] = bias;
  j["normalized"] = normalized;
  json widgets = json::array(), classes = json::array();
  for (const auto& c : components) {
    json o;
    if (!c.name.empty()) o["name"] = c.name;
    o["rgba"] = {c.rgba.r, c.rgba.g, c.rgba.b, c.rgba.a};
    auto range = [&] {
      if (c.g0 != 0.0) o["gradient_min"] = c.g0;
      if (std::isfinite(c.g1)) o["gradient_max"] = c.g1;
    };
    switch (c.kind) {
      case Tf2dComponent::Kind::Box:
        o["type"] = "box";
        o["value"] = {c.v0, c.v1};
        range();
        widgets.push_back(o);
        break;
      case Tf2dComponent::Kind::Triangle:
        o["type"] = "triangle";
        o["value"] = c.v0;
        o["half_width"] = c.halfWidth;
        o["gradient_top"] = c.gradientTop;
        range();
        widgets.push_back(o);
        break;
      case Tf2dComponent::Kind::Levoy:
        o["type"] = "levoy";
        o["value"] = c.v0;
        o["radius_mm"] = c.radiusMm;
        widgets.push_back(o);
        break;
      case Tf2dComponent::Kind::Class:
        o["value"] = membershipJson(c.value);
        if (c.gradient.shape != Membership::Shape::All) o["gradient"] = membershipJson(c.gradient);
        classes.push_back(o);
        break;
    }
  }
  if (!widgets.empty()) j["widgets"] = widgets;
  if (!classes.empty()) j["classes"] = classes;
  return j.dump(2);
}

// ---------------------------------------------------------------------------
// Presets: fuzzy classifications (Barillot) for CT and MR.

namespace {

Tf2dComponent tissue(const std::string& name, Membership value, glm::dvec4 rgba, Membership gradient = {}) {
  Tf2dComponent c;
  c.kind = Tf2dComponent::Kind::Class;
  c.name = name;
  c.value = value;
  c.gradient = gradient;
  c.rgba = rgba;
  return c;
}

const std::map<std::string, std::shared_ptr<const TransferFunction2D>>& presets2d() {
  static const std::map<std::string, std::shared_ptr<const TransferFunction2D>> table = [] {
    std::map<std::string, std::shared_ptr<const TransferFunction2D>> m;
    {
      // CT, HU, gradients in HU per mm, opacity per 1 mm. Air is
      // transparent and dilutes the colour of partial-volume voxels at the
      // skin; soft tissue shows only where its gradient is high (its
      // boundaries, the skin above all: the head's joint histogram,
      // `slitview info default --histogram2d`, has the air / tissue arch
      // up to about 700 HU/mm and the tissue's own noise below 40), so
      // that the head's interior stays clear; bone is opaque.
      auto t = std::make_shared<TransferFunction2D>();
      t->name = "ct-fuzzy";
      t->referenceStepMm = 1.0;
      t->components = {
          tissue("air", Membership::ramp(-300, -700), {0.0, 0.0, 0.0, 0.0}),
          tissue("soft tissue", Membership::trapezoid(-700, -300, 150, 300), {0.92, 0.62, 0.52, 0.1},
                 Membership::ramp(40, 200)),
          tissue("bone", Membership::ramp(150, 600), {1.0, 0.96, 0.88, 0.7}),
      };
      m[t->name] = t;
    }
    {
      // MR, values as fractions of the volume's range (gradients: of the
      // range per mm). Background transparent, tissue faint where it
      // changes, bright tissue (fat, enhancing vessels) brighter.
      auto t = std::make_shared<TransferFunction2D>();
      t->name = "mr-fuzzy";
      t->referenceStepMm = 1.0;
      t->normalized = true;
      t->components = {
          tissue("background", Membership::ramp(0.12, 0.04), {0.0, 0.0, 0.0, 0.0}),
          tissue("tissue", Membership::trapezoid(0.04, 0.12, 0.5, 0.7), {0.85, 0.65, 0.55, 0.08},
                 Membership::ramp(0.005, 0.03)),
          tissue("bright", Membership::ramp(0.5, 0.8), {1.0, 1.0, 0.9, 0.15}),
      };
      m[t->name] = t;
    }
    return m;
  }();
  return table;
}

}  // namespace

std::vector<std::string> TransferFunction2D::presetNames() {
  std::vector<std::string> names;
  for (const auto& [k, v] : presets2d()) names.push_back(k);
  return names;
}

std::shared_ptr<const TransferFunction2D> TransferFunction2D::findPreset(const std::string& name) {
  auto it = presets2d().find(name);
  return it == presets2d().end() ? nullptr : it->second;
}

// ---------------------------------------------------------------------------
// Gradients and support checks.

double gradientMagnitudeAt(const Volume& v, const glm::dvec3& p) {
  glm::dvec3 g;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    const double h = v.spacingMm[a];
    e[a] = h;
    g[a] = (v.sampleTrilinear(p + e) - v.sampleTrilinear(p - e)) / (2.0 * h);
  }
  return glm::length(g);
}

double gradientMagnitudeBound(const Volume& v) {
  glm::dvec3 mx(0.0);
  const glm::ivec3 n = v.dims;
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const int i[3] = {x, y, z};
        for (int a = 0; a < 3; ++a) {
          int lo[3] = {x, y, z}, hi[3] = {x, y, z};
          lo[a] = std::max(i[a] - 1, 0);
          hi[a] = std::min(i[a] + 1, n[a] - 1);
          const double d = std::abs(static_cast<double>(v.at(hi[0], hi[1], hi[2])) - v.at(lo[0], lo[1], lo[2]));
          mx[a] = std::max(mx[a], d / (2.0 * v.spacingMm[a]));
        }
      }
  return glm::length(mx);
}

const char* transferFunction2DMethods() { return "reference, cpu and raycast"; }

void checkTransferFunction2D(const TransferFunction& tf, const RenderSettings& settings, const std::string& method,
                             bool supported) {
  if (!tf.isTwoD()) return;
  if (!supported)
    throw SettingsError(concat("--tf: '", tf.name, "' is a 2D transfer function (value x gradient magnitude); --method ",
                               method, " cannot classify by gradient; use --method ", transferFunction2DMethods()));
  if (settings.mode == RenderMode::Isosurface)
    throw SettingsError(concat("--tf: '", tf.name, "' is a 2D transfer function: it applies in --mode composite (iso "
                               "colours its surface through a 1D function)"));
  if (settings.preIntegration.value_or(false))
    throw SettingsError(concat("--pre-integration: not with the 2D transfer function '", tf.name,
                               "' (the table is over value pairs only)"));
  if (settings.antialias > 0.0)
    throw SettingsError(concat("--antialias: not with the 2D transfer function '", tf.name, "'"));
}

}  // namespace slitview
