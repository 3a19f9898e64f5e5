// MPI behind fjtune::Ranks: see mpi.hpp.
#include "mpi.hpp"

#include <fmt/format.h>

#include <climits>
#include <cstdlib>
#include <string>
#include <vector>

#include "fjtune/error.hpp"

#ifdef FJTUNE_HAVE_MPI
// The C API alone (OpenMPI and MPICH otherwise pull in their deprecated C++ bindings).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace fjtune::cli {
namespace {

// The size of the launch from the process manager's environment (0: not launched by one).
long launched_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"}) {
    if (const char* v = std::getenv(name)) return std::max(1L, std::atol(v));
  }
  return std::getenv("PMIX_RANK") ? 1 : 0;
}

#ifdef FJTUNE_HAVE_MPI
class MpiRanks final : public Ranks {
 public:
  MpiRanks(MPI_Comm comm, bool owned) : comm_(comm), owned_(owned) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  ~MpiRanks() override {
    if (owned_) MPI_Comm_free(&comm_);
  }
  MpiRanks(const MpiRanks&) = delete;
  MpiRanks& operator=(const MpiRanks&) = delete;
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  std::vector<std::byte> all_gather(std::span<const std::byte> mine) const override {
    if (mine.size() > static_cast<std::size_t>(INT_MAX)) throw std::length_error("MPI all_gather: more than 2 GB from one rank");
    int n = static_cast<int>(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(size_)), displacements(static_cast<std::size_t>(size_));
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
    long total = 0;
    for (int k = 0; k < size_; ++k) {
      displacements[static_cast<std::size_t>(k)] = static_cast<int>(total);
      total += counts[static_cast<std::size_t>(k)];
      if (total > INT_MAX) throw std::length_error("MPI all_gather: more than 2 GB in all");
    }
    std::vector<std::byte> all(static_cast<std::size_t>(total));
    MPI_Allgatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displacements.data(), MPI_BYTE, comm_);
    return all;
  }
  bool any(bool flag) const override {
    int v = flag ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_LOR, comm_);
    return v != 0;
  }
  std::unique_ptr<Ranks> split() const override {
    MPI_Comm c;
    MPI_Comm_dup(comm_, &c);
    return std::make_unique<MpiRanks>(c, true);
  }

 private:
  MPI_Comm comm_;
  bool owned_;
  int rank_ = 0, size_ = 1;
};
#endif

}  // namespace

bool mpi_available() {
#ifdef FJTUNE_HAVE_MPI
  return true;
#else
  return false;
#endif
}

MpiSession::MpiSession([[maybe_unused]] int* argc, [[maybe_unused]] char*** argv) {
  const long size = launched_size();
  if (size == 0) return;
#ifdef FJTUNE_HAVE_MPI
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_MULTIPLE, &provided);
  started_ = true;
  if (provided < MPI_THREAD_MULTIPLE)
    throw InputError(fmt::format("the MPI library gives thread support level {} and fjtune needs MPI_THREAD_MULTIPLE ({}): "
                                 "tune's chains run their collectives in threads",
                                 provided, MPI_THREAD_MULTIPLE));
  int world = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &world);
  if (world > 1) ranks_ = std::make_unique<MpiRanks>(MPI_COMM_WORLD, false);
#else
  if (size > 1)
    throw InputError(fmt::format("launched as {} MPI ranks, but this fjtune was built without MPI (install libopenmpi-dev "
                                 "and rebuild; cmake prints whether it found MPI): each rank would run the whole command "
                                 "into the same folder",
                                 size));
#endif
}

MpiSession::~MpiSession() {
#ifdef FJTUNE_HAVE_MPI
  ranks_.reset();
  if (started_) MPI_Finalize();
#endif
}

void MpiSession::abort(int code) const {
#ifdef FJTUNE_HAVE_MPI
  if (started_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

}  // namespace fjtune::cli
