#pragma once
// Runs fn(i) for i = 0 … n-1 on up to `threads` threads (0: every core). Work is handed out one
// index at a time, and each result belongs to its index, so what the caller collects does not
// depend on the thread count. fn must be safe to call concurrently for different i.
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace fjtune {

// Threads for a request: the request if > 0, else every core. (The library reads no environment:
// the fjtune command applies FJTUNE_THREADS to the configuration it passes down.)
inline unsigned resolve_threads(long requested) {
  if (requested > 0) return static_cast<unsigned>(requested);
  return std::max(1u, std::thread::hardware_concurrency());
}

template <class Fn>
void parallel_for(long n, long threads, Fn&& fn) {
  const unsigned workers = std::min<unsigned>(resolve_threads(threads), static_cast<unsigned>(std::max(1L, n)));
  std::atomic<long> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (long i; (i = next.fetch_add(1)) < n;) {
      try {
        fn(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  if (workers <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < workers; ++t) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace fjtune
