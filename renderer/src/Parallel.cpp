#include "slitview/renderer/Parallel.h"

#include <memory>
#include <mutex>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "slitview/renderer/Error.h"

namespace slitview {

namespace {
std::mutex gMutex;
std::unique_ptr<tbb::global_control> gControl;
int gThreads = 0;
}  // namespace

void setThreadCount(int n) {
  if (n < 0) throw SettingsError(concat("threads: ", n, " must be >= 1 (0 = all cores)"));
  std::lock_guard<std::mutex> lock(gMutex);
  gControl.reset();
  gThreads = n;
  if (n > 0) gControl = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, n);
}

int threadCount() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

void parallelFor(int begin, int end, int grain, const std::function<void(int, int)>& body) {
  if (end <= begin) return;
  if (grain < 1) grain = 1;
  tbb::parallel_for(tbb::blocked_range<int>(begin, end, static_cast<std::size_t>(grain)),
                    [&](const tbb::blocked_range<int>& r) { body(r.begin(), r.end()); });
}

}  // namespace slitview
