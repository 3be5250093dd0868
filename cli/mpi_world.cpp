#include "cli/mpi_world.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>

#ifdef HOVERLAB_HAVE_MPI
#include <mpi.h>
#endif

namespace hoverlab::cli {

namespace {

// The environment an MPI launcher gives each process it starts.
bool StartedByLauncher() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

#ifdef HOVERLAB_HAVE_MPI
void Finalize() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}

void Check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

constexpr int kLengthTag = 1, kChunkTag = 2;
constexpr std::size_t kChunk = std::size_t{1} << 30;
#endif

}  // namespace

bool MpiWorld::Available() {
#ifdef HOVERLAB_HAVE_MPI
  return true;
#else
  return false;
#endif
}

std::string MpiWorld::LauncherWithoutMpi() {
  if (Available() || !StartedByLauncher()) return "";
  return "this hoverlab was built without MPI (HOVERLAB_WITH_MPI off or no MPI found), so each rank "
         "flies the whole Monte Carlo on its own; use --shard k/n and hoverlab merge, or rebuild with "
         "libopenmpi-dev installed";
}

MpiWorld::MpiWorld() {
#ifdef HOVERLAB_HAVE_MPI
  if (!StartedByLauncher()) return;
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) {
    Check(MPI_Init(nullptr, nullptr), "MPI_Init");
    std::atexit(Finalize);
  }
  Check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  Check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
#endif
}

MpiWorld& MpiWorld::Get() {
  static MpiWorld world;
  return world;
}

bool MpiWorld::AllOk(bool ok) const {
#ifdef HOVERLAB_HAVE_MPI
  if (size_ > 1) {
    int mine = ok ? 1 : 0, all = 0;
    Check(MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD), "MPI_Allreduce");
    return all == 1;
  }
#endif
  return ok;
}

std::vector<std::string> MpiWorld::GatherToRoot(const std::string& text) const {
  std::vector<std::string> texts;
  if (rank_ == 0) texts.push_back(text);
#ifdef HOVERLAB_HAVE_MPI
  if (size_ == 1) return texts;
  if (rank_ != 0) {
    const std::uint64_t length = text.size();
    Check(MPI_Send(&length, 1, MPI_UINT64_T, 0, kLengthTag, MPI_COMM_WORLD), "MPI_Send");
    for (std::size_t at = 0; at < text.size(); at += kChunk) {
      const int count = static_cast<int>(std::min(kChunk, text.size() - at));
      Check(MPI_Send(text.data() + at, count, MPI_CHAR, 0, kChunkTag, MPI_COMM_WORLD), "MPI_Send");
    }
    return texts;
  }
  for (int source = 1; source < size_; ++source) {
    std::uint64_t length = 0;
    Check(MPI_Recv(&length, 1, MPI_UINT64_T, source, kLengthTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
    std::string received(static_cast<std::size_t>(length), '\0');
    for (std::size_t at = 0; at < received.size(); at += kChunk) {
      const int count = static_cast<int>(std::min(kChunk, received.size() - at));
      Check(MPI_Recv(received.data() + at, count, MPI_CHAR, source, kChunkTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
    }
    texts.push_back(std::move(received));
  }
#endif
  return texts;
}

}  // namespace hoverlab::cli
