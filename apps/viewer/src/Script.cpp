#include "slitview/viewer/Script.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "slitview/renderer/Error.h"

namespace slitview::viewer {

namespace {

std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

double number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  double d = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(d)) throw SettingsError(concat(what, ": expected a number, got '", text, "'"));
  return d;
}

int positiveCount(const std::string& text, const std::string& what) {
  double d = number(text, what);
  if (d < 1 || d != std::floor(d) || d > 1e6) throw SettingsError(concat(what, ": expected a positive whole number, got '", text, "'"));
  return static_cast<int>(d);
}

}  // namespace

std::vector<double> parseNumberList(const std::string& text, std::size_t n, const std::string& what) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) v.push_back(number(trim(item), what));
  if (v.size() != n) throw SettingsError(concat(what, ": expected ", n, " comma-separated numbers, got '", text, "'"));
  return v;
}

Command parseCommand(const std::string& rawLine, int lineNumber, const std::string& where) {
  Command c;
  c.line = lineNumber;
  c.text = trim(rawLine);
  auto w = words(c.text);
  const std::string at = concat(where, ":", lineNumber);
  auto fail = [&](const std::string& msg) -> Command { throw SettingsError(concat(at, ": ", msg, " (in '", c.text, "')")); };
  auto need = [&](std::size_t n, const char* usage) {
    if (w.size() != n) fail(concat("expected ", usage));
  };
  if (w.empty()) fail("empty command");
  const std::string& verb = w[0];
  try {
    if (verb == "set") {
      if (w.size() < 3) fail("expected set KEY VALUE");
      c.kind = CommandKind::Set;
      c.key = w[1];
      // The value is the rest of the line (file names may hold spaces).
      auto pos = c.text.find(w[1], 3) + w[1].size();
      c.arg = trim(c.text.substr(pos));
    } else if (verb == "eye") {
      need(2, "eye X,Y,Z");
      c.kind = CommandKind::Eye;
      auto v = parseNumberList(w[1], 3, "eye");
      c.numbers = glm::dvec4(v[0], v[1], v[2], 0);
    } else if (verb == "tf") {
      if (w.size() < 2) fail("expected tf key|delete|preset|load|save ...");
      if (w[1] == "key") {
        need(4, "tf key VALUE R,G,B,A");
        c.kind = CommandKind::TfKey;
        c.value = number(w[2], "tf key VALUE");
        auto v = parseNumberList(w[3], 4, "tf key R,G,B,A");
        c.numbers = glm::dvec4(v[0], v[1], v[2], v[3]);
        for (int i = 0; i < 4; ++i)
          if (c.numbers[i] < 0 || c.numbers[i] > 1) fail("R,G,B,A must each be in [0, 1]");
      } else if (w[1] == "delete") {
        need(3, "tf delete VALUE");
        c.kind = CommandKind::TfDelete;
        c.value = number(w[2], "tf delete VALUE");
      } else if (w[1] == "preset" || w[1] == "load" || w[1] == "save") {
        need(3, "tf preset NAME, tf load FILE or tf save FILE");
        c.kind = w[1] == "preset" ? CommandKind::TfPreset : w[1] == "load" ? CommandKind::TfLoad : CommandKind::TfSave;
        c.arg = w[2];
      } else {
        fail(concat("unknown tf command '", w[1], "' (expected key, delete, preset, load or save)"));
      }
    } else if (verb == "display") {
      if (w.size() == 3 && w[1] == "save") {
        c.kind = CommandKind::DisplaySave;
        c.arg = w[2];
      } else {
        need(2, "display PRESET|FILE or display save FILE");
        c.kind = CommandKind::Display;
        c.arg = w[1];
      }
    } else if (verb == "camera") {
      need(2, "camera AZ,EL[,DIST]");
      c.kind = CommandKind::Camera;
      std::vector<double> v;
      try {
        v = parseNumberList(w[1], 3, "camera");
      } catch (const SettingsError&) {
        v = parseNumberList(w[1], 2, "camera AZ,EL[,DIST]");
        v.push_back(-1.0);
      }
      c.numbers = glm::dvec4(v[0], v[1], v[2], 0);
    } else if (verb == "drag-eye") {
      need(3, "drag-eye X,Y,Z STEPS");
      c.kind = CommandKind::DragEye;
      auto v = parseNumberList(w[1], 3, "drag-eye");
      c.numbers = glm::dvec4(v[0], v[1], v[2], 0);
      c.count = positiveCount(w[2], "drag-eye STEPS");
    } else if (verb == "orbit-drag") {
      need(3, "orbit-drag DAZ,DEL STEPS");
      c.kind = CommandKind::OrbitDrag;
      auto v = parseNumberList(w[1], 2, "orbit-drag");
      c.numbers = glm::dvec4(v[0], v[1], 0, 0);
      c.count = positiveCount(w[2], "orbit-drag STEPS");
    } else if (verb == "wait") {
      need(1, "wait");
      c.kind = CommandKind::Wait;
    } else if (verb == "frames") {
      need(2, "frames K");
      c.kind = CommandKind::Frames;
      c.count = positiveCount(w[1], "frames K");
    } else if (verb == "screenshot" || verb == "save-scene" || verb == "save-frames" || verb == "save-eye" ||
               verb == "save-top") {
      need(2, concat(verb, " FILE").c_str());
      c.kind = verb == "screenshot"    ? CommandKind::Screenshot
               : verb == "save-scene"  ? CommandKind::SaveScene
               : verb == "save-frames" ? CommandKind::SaveFrames
               : verb == "save-eye"    ? CommandKind::SaveEye
                                       : CommandKind::SaveTop;
      c.arg = w[1];
    } else if (verb == "record") {
      if (w.size() != 2 && w.size() != 3) fail("expected record FILE.gif [N]");
      c.kind = CommandKind::Record;
      c.arg = w[1];
      c.count = w.size() == 3 ? positiveCount(w[2], "record N") : 24;
    } else if (verb == "quit") {
      need(1, "quit");
      c.kind = CommandKind::Quit;
    } else {
      fail(concat("unknown command '", verb,
                  "' (expected set, eye, tf, display, camera, drag-eye, orbit-drag, wait, frames, screenshot, "
                  "save-scene, save-frames, save-eye, save-top, record or quit)"));
    }
  } catch (const SettingsError& e) {
    std::string m = e.what();
    if (m.rfind(at, 0) == 0) throw;
    throw SettingsError(concat(at, ": ", m));
  }
  return c;
}

std::vector<Command> parseScript(const std::string& text, const std::string& where) {
  std::vector<Command> out;
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    if (trim(line).empty()) continue;
    out.push_back(parseCommand(line, n, where));
  }
  return out;
}

std::vector<Command> readScript(const std::filesystem::path& file) {
  std::ifstream f(file);
  if (!f) throw InputError(concat(file.string(), ": cannot read the script"));
  std::stringstream ss;
  ss << f.rdbuf();
  return parseScript(ss.str(), file.string());
}

}  // namespace slitview::viewer
