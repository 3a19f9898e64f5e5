// The process's MPI ranks, as main set them (commands.hpp).
#include "commands.hpp"
#include "fjtune/ranks.hpp"

namespace fjtune::cli {
namespace {
const Ranks* g_ranks = nullptr;
}

const Ranks* process_ranks() { return g_ranks; }
void set_process_ranks(const Ranks* ranks) { g_ranks = ranks; }
bool writes_results() { return !g_ranks || g_ranks->rank() == 0; }

}  // namespace fjtune::cli
