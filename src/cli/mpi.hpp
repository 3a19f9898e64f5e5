#pragma once
// MPI for the fjtune executable (issue 13): `mpirun -np K fjtune robustness …` and `mpirun -np K
// fjtune tune --robust …` split their independent runs across K processes (fjtune/ranks.hpp).
// MPI starts only when the process was launched by mpirun (or another process manager that sets
// OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK), so a plain `fjtune …` never touches it. OpenMPI
// is optional at build time (FJTUNE_MPI); a launch of more than one rank by a build without it
// is refused rather than run K times into one folder.
#include <memory>

#include "fjtune/ranks.hpp"

namespace fjtune::cli {

class MpiSession {
 public:
  // Starts MPI when launched by mpirun (threads: MPI_THREAD_MULTIPLE, for tune's chains); throws
  // InputError when launched with more than one rank by a build without MPI, or when the MPI
  // library cannot give the thread support tune needs.
  MpiSession(int* argc, char*** argv);
  ~MpiSession();  // MPI_Finalize
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  // The ranks of a launch of more than one (null: one process).
  const Ranks* ranks() const { return ranks_.get(); }
  // After an error on this rank: ends every rank with `code` (the others may be waiting for it).
  [[noreturn]] void abort(int code) const;

 private:
  bool started_ = false;
  std::unique_ptr<Ranks> ranks_;
};

// Whether this fjtune was built with MPI.
bool mpi_available();

}  // namespace fjtune::cli
