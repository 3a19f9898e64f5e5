#pragma once
// Work split across processes (issue 13): `mpirun -np K fjtune robustness …` and `mpirun -np K
// fjtune tune --robust …` give each of K ranks a contiguous block of the independent runs (the
// Monte Carlo draws of a round, the sweep points, the worst-case searches, the margins, the
// plants of a robust assessment); every rank then receives every block, in rank order, and so
// holds the single-process run's numbers bit for bit (each run depends only on its index, never
// on where it ran). Rank 0 writes the files.
//
//   the libraries ─► const Ranks* (nullptr: one process) ─► share_of / all_gather / any
//   the executable ─► src/cli/mpi.cpp: MPI (OpenMPI, optional at build time) behind this interface
//
// The libraries never see MPI: a program that links them needs no MPI, and a test can give them
// any Ranks. Every call here is collective: every rank makes the same calls in the same order
// (on one Ranks object: a thread that runs its own sequence of collectives takes its own split()).
#include <cstddef>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace fjtune {

class Ranks {
 public:
  virtual ~Ranks() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Every rank's bytes, concatenated in rank order, on every rank.
  virtual std::vector<std::byte> all_gather(std::span<const std::byte> mine) const = 0;
  // Whether `flag` is true on any rank: a decision every rank then takes alike (a stop, a deadline).
  virtual bool any(bool flag) const = 0;
  // A communicator of the same ranks for one thread's own sequence of collectives.
  virtual std::unique_ptr<Ranks> split() const = 0;
};

// The block [begin, end) of n jobs that rank r of k takes: contiguous, sizes differing by at most 1.
inline std::pair<long, long> share_of(long n, int r, int k) {
  return {n * r / k, n * (r + 1) / k};
}
inline std::pair<long, long> share_of(long n, const Ranks* ranks) {
  return ranks ? share_of(n, ranks->rank(), ranks->size()) : std::pair<long, long>{0, n};
}
inline bool any_rank(const Ranks* ranks, bool flag) { return ranks ? ranks->any(flag) : flag; }

// The bytes of what a rank computed, for all_gather: trivially copyable values and strings.
class ByteWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::byte*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put(const std::string& s) {
    put(s.size());
    const auto* p = reinterpret_cast<const std::byte*>(s.data());
    bytes_.insert(bytes_.end(), p, p + s.size());
  }
  std::span<const std::byte> bytes() const { return bytes_; }

 private:
  std::vector<std::byte> bytes_;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const std::byte> bytes) : bytes_(bytes) {}
  template <class T>
  void get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    take(&v, sizeof(T));
  }
  void get(std::string& s) {
    std::size_t n = 0;
    get(n);
    s.resize(n);
    take(s.data(), n);
  }
  bool done() const { return at_ == bytes_.size(); }

 private:
  void take(void* out, std::size_t n) {
    if (n > bytes_.size() - at_) throw std::logic_error("ByteReader: read past the gathered bytes");
    std::memcpy(out, bytes_.data() + at_, n);
    at_ += n;
  }
  std::span<const std::byte> bytes_;
  std::size_t at_ = 0;
};

// Runs run(begin, end) on this rank's share of [0, n) (all of it with no ranks), writes each of
// its results with put(writer, i), and reads every rank's back, in order, with get(reader, i)
// (this rank's own too: the same values): on return every rank holds every i's result. `put` and
// `get` must write and read the same bytes.
template <class Run, class Put, class Get>
void run_shared(long n, const Ranks* ranks, Run&& run, Put&& put, Get&& get) {
  const auto [begin, end] = share_of(n, ranks);
  run(begin, end);
  if (!ranks || ranks->size() == 1) return;
  ByteWriter w;
  for (long i = begin; i < end; ++i) put(w, i);
  const std::vector<std::byte> all = ranks->all_gather(w.bytes());
  ByteReader r(all);
  for (long i = 0; i < n; ++i) get(r, i);
  if (!r.done()) throw std::logic_error("run_shared: gathered bytes left unread");
}

// The sum of `value` over the ranks (on every rank): e.g. the simulations every rank ran.
inline long sum_over_ranks(const Ranks* ranks, long value) {
  if (!ranks || ranks->size() == 1) return value;
  ByteWriter w;
  w.put(value);
  const std::vector<std::byte> all = ranks->all_gather(w.bytes());
  ByteReader r(all);
  long sum = 0;
  for (int k = 0; k < ranks->size(); ++k) {
    long v = 0;
    r.get(v);
    sum += v;
  }
  return sum;
}

}  // namespace fjtune
