#include "common/file_io.h"

#include <algorithm>

#include <openssl/evp.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "hoverlab_version.h"
#include "common/errors.h"
#include "common/output_paths.h"

namespace hoverlab {

const char* Version() { return HOVERLAB_VERSION; }

namespace {

// Asks the kernel for transparent huge pages (2 MiB) under the whole 2 MiB blocks of a large
// buffer before it is first written, so that the first write faults once a block instead of
// once every 4 KiB. On a virtual machine each small fault costs about 3 us (a 15 MB batch of
// matrix problems took 3 700 of them, 5 us a problem). Advice only: where transparent huge
// pages are off, or the buffer is small, nothing changes.
void AdviseHugePages(char* data, std::size_t size) {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{1} << 21;
  const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(data) + size) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)size;
#endif
}

}  // namespace

std::string ReadFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, 0, "", "is a directory, not a file: give the path of the file itself");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", std::string("cannot open file: ") + std::strerror(errno));
  // Read in large blocks straight into the string (a stringstream copies every byte twice more,
  // which was a tenth of a batch `hoverlab care`); works for pipes too, whose size is unknown.
  // A regular file is read in one block of its size (plus one byte to see the end), so the
  // string is neither copied nor zero-filled more than once.
  std::size_t first_block = std::size_t{1} << 16;
  if (std::filesystem::is_regular_file(path, ec)) {
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (!ec) first_block = std::max<std::size_t>(first_block, static_cast<std::size_t>(size) + 1);
  }
  std::string bytes;
  std::size_t used = 0;
  for (std::size_t block = first_block;; block = std::min<std::size_t>(2 * block, std::size_t{1} << 26)) {
    if (bytes.capacity() < used + block) {
      bytes.reserve(used + block);
      AdviseHugePages(bytes.data(), bytes.capacity());
    }
    bytes.resize(used + block);
    in.read(bytes.data() + used, static_cast<std::streamsize>(block));
    used += static_cast<std::size_t>(in.gcount());
    if (!in) break;
  }
  if (in.bad()) throw InputError(path, 0, "", "read error");
  bytes.resize(used);
  return bytes;
}

std::string Sha256Hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256 computation failed");
  }
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(2 * length);
  for (unsigned int i = 0; i < length; ++i) {
    out.push_back(kHex[digest[i] >> 4]);
    out.push_back(kHex[digest[i] & 0xF]);
  }
  return out;
}

void WriteFileAtomic(const std::string& path, const std::string& contents) {
  // An output the user named that cannot be written (missing directory, no
  // permission, full disk) is theirs to fix: InputError, exit 2.
  const std::string temporary = path + ".tmp." + std::to_string(::getpid());
  const int slot = RegisterInterruptCleanup(temporary);
  std::FILE* file = std::fopen(temporary.c_str(), "wb");
  if (file == nullptr) {
    const std::string reason = std::strerror(errno);
    UnregisterInterruptCleanup(slot);
    throw InputError(path, 0, "", "cannot write the output file: " + reason);
  }
  const bool written = std::fwrite(contents.data(), 1, contents.size(), file) == contents.size();
  const bool flushed = std::fflush(file) == 0 && ::fsync(::fileno(file)) == 0;
  const bool closed = std::fclose(file) == 0;
  if (!written || !flushed || !closed || std::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(temporary.c_str());
    UnregisterInterruptCleanup(slot);
    throw InputError(path, 0, "", "cannot write the output file: " + reason);
  }
  UnregisterInterruptCleanup(slot);
}

}  // namespace hoverlab
