#include "slitview/renderer/Error.h"

#include <cstdio>
#include <cstdlib>

namespace slitview {

void checkFailed(const char* cond, const char* file, int line, const std::string& why) {
  std::fprintf(stderr, "slitview: internal check failed at %s:%d: %s%s%s\n", file, line, cond,
               why.empty() ? "" : ": ", why.c_str());
  std::abort();
}

}  // namespace slitview
