// slitview error channels.
//
// Three channels, as in docs/architecture.md:
//  - InputError: bad input from outside (a file, a config, a command-line
//    value). The message names the file or option and what was expected.
//    The command line maps it to exit code 3.
//  - SettingsError: a setting that cannot be honoured (step <= 0, image size
//    0, ...). Exit code 2 on the command line.
//  - SV_CHECK: broken internal contracts; always on, prints the condition.
//  Where "no result" is a normal outcome, functions return std::optional.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace slitview {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SettingsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Build "file: message" messages without iostream noise at call sites.
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

[[noreturn]] void checkFailed(const char* cond, const char* file, int line, const std::string& why);

}  // namespace slitview

#define SV_CHECK(cond, ...)                                                            \
  do {                                                                                 \
    if (!(cond)) ::slitview::checkFailed(#cond, __FILE__, __LINE__, ::slitview::concat(__VA_ARGS__)); \
  } while (0)
