#include "app/workflows/parallel.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace binpick::app {

int DefaultWorkers() { return std::max(1, static_cast<int>(std::thread::hardware_concurrency())); }

void ForEachInParallel(size_t n, int workers, const std::function<void(size_t)>& fn,
                       const ProgressFn& progress) {
  std::atomic<size_t> next{0};
  int done = 0;
  std::mutex mutex;
  std::string failure;
  auto work = [&] {
    for (size_t i = next++; i < n; i = next++) {
      try {
        fn(i);
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex);
        if (failure.empty()) failure = e.what();
        next = n;
      }
      std::lock_guard lock(mutex);
      ++done;
      if (progress) progress({done, static_cast<int>(n), ""});
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < std::max(1, workers); ++w) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
  if (!failure.empty()) throw std::runtime_error(failure);
}

}  // namespace binpick::app
