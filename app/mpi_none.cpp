// MPI mode of the job layer when odestudy is built without MPI (ODESTUDY_WITH_MPI=OFF): a run
// under mpirun is refused on every rank (rank 0 says why), instead of every rank running the
// whole command and writing the same files.
#include "app/common.hpp"
#include "app/jobs_backend.hpp"

namespace odestudy::app {

MpiRanks::MpiRanks() {
  throw UsageError(
      "mpirun: this odestudy was built without MPI (ODESTUDY_WITH_MPI=OFF); run it without "
      "mpirun (--jobs N uses N processes of this machine), or build it with MPI");
}

MpiRanks::~MpiRanks() = default;

std::optional<Stop> MpiRanks::lead(Scheduler&, double) {
  return std::nullopt;
}

void MpiRanks::serve(const Plan&) {}

void MpiRanks::abort(int code) {
  std::_Exit(code);
}

}  // namespace odestudy::app
