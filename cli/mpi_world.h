// The MPI job a `hoverlab validate` process may be one rank of
// (docs/monte-carlo.md, "MPI"): `mpirun -np R hoverlab validate ...` spreads
// the Monte Carlo runs over the R ranks, each flying shard rank+1 of R, and
// rank 0 combines them and writes the report once.
//
// MPI is initialised only when the process was started by an MPI launcher
// (its environment carries the rank: OMPI_COMM_WORLD_SIZE for Open MPI,
// PMI_SIZE for MPICH and Hydra), so a plain `hoverlab validate` never
// touches MPI; MPI_Finalize runs at exit. A build without MPI (the CMake
// option HOVERLAB_WITH_MPI, on when MPI is found) is always a world of one,
// and says so when it is started under a launcher.
#pragma once

#include <string>
#include <vector>

namespace hoverlab::cli {

class MpiWorld {
 public:
  // The world of this process, initialised on first use.
  static MpiWorld& Get();

  int rank() const { return rank_; }
  int size() const { return size_; }

  // Whether every rank passed `ok` (collective: every rank must call it).
  bool AllOk(bool ok) const;

  // Rank 0 receives every rank's `text` (its own first), in rank order;
  // the other ranks receive nothing (collective). Sent in chunks, so a
  // text may be larger than an MPI count allows.
  std::vector<std::string> GatherToRoot(const std::string& text) const;

  // Whether this build can spread work over MPI ranks.
  static bool Available();
  // Set when the process runs under an MPI launcher that this build cannot
  // join (built without MPI): what to tell the user.
  static std::string LauncherWithoutMpi();

 private:
  MpiWorld();
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace hoverlab::cli
