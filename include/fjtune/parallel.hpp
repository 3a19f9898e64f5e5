#pragma once
// Runs fn(i) for i = 0 … n-1 on up to `threads` threads (0: every core). Work is handed out one
// index at a time, and each result belongs to its index, so what the caller collects does not
// depend on the thread count. fn must be safe to call concurrently for different i.
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fjtune/error.hpp"

namespace fjtune {

// Threads for a request: the request if > 0, else the environment's FJTUNE_THREADS if set (so
// that one command line can be run with any thread count and give the same files; 0 or empty:
// every core), else every core. A FJTUNE_THREADS that is not an integer from 0 to 1024 is refused
// (InputError), not ignored.
inline unsigned resolve_threads(long requested) {
  if (requested > 0) return static_cast<unsigned>(requested);
  const unsigned every_core = std::max(1u, std::thread::hardware_concurrency());
  const char* env = std::getenv("FJTUNE_THREADS");
  if (!env || !*env) return every_core;
  const std::string text(env);
  const bool digits = text.size() <= 4 && text.find_first_not_of("0123456789") == std::string::npos;
  const long n = digits ? std::stol(text) : -1;
  if (n < 0 || n > 1024)
    throw InputError("FJTUNE_THREADS=" + text.substr(0, 40) + ": expected an integer from 1 to 1024 (0 or unset: every core)");
  return n == 0 ? every_core : static_cast<unsigned>(n);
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
