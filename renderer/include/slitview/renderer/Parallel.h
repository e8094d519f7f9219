// One task scheduler for the whole project (oneTBB): every parallel loop in
// slitview goes through parallelFor, and setThreadCount (the commands'
// --threads) bounds them all.
#pragma once

#include <functional>

namespace slitview {

// Threads parallel loops may use: 0 = all the machine's cores (the default).
// n < 0 throws SettingsError. Holds until the next call.
void setThreadCount(int n);
// The number of threads loops run on now (>= 1).
int threadCount();

// Calls body(begin, end) on disjoint sub-ranges that cover [begin, end),
// in parallel, each sub-range no longer than grain (>= 1). Exceptions thrown
// by body are rethrown (the first one) after the loop.
void parallelFor(int begin, int end, int grain, const std::function<void(int, int)>& body);

}  // namespace slitview
