#pragma once
/// @file
/// Items of independent work on the machine's cores.

#include <cstddef>
#include <functional>

#include "app/workflows/progress.h"

namespace binpick::app {

/// The machine's cores (at least 1): the default number of workers.
int DefaultWorkers();

/// Runs `fn(i)` for i = 0 … n − 1 on `workers` threads. `progress`, when given, is called
/// after each item with the items done so far, from the worker that did it, one call at a
/// time. The first exception stops the items not yet begun; its message is rethrown as
/// std::runtime_error once every thread has ended.
void ForEachInParallel(size_t n, int workers, const std::function<void(size_t)>& fn,
                       const ProgressFn& progress = {});

}  // namespace binpick::app
