// Compares the self-test output of a Cortex-M image (QEMU) with the host
// build of the same source: `exact` demands identical text (fixed point);
// `float` parses the hex words after m/v/s/p as IEEE singles and allows a
// relative difference of 1e-6 (everything else must be identical).
// Prints how many words were bit-identical. Exit 0 on agreement.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

static std::vector<std::string> Lines(const char* path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("c ", 0) == 0 || line.rfind("init ", 0) == 0 || line == "done") out.push_back(line);
  return out;
}

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: selftest_compare exact|float HOST.txt TARGET.txt\n";
    return 2;
  }
  const bool exact = std::strcmp(argv[1], "exact") == 0;
  const auto host = Lines(argv[2]), target = Lines(argv[3]);
  if (host.size() != target.size() || host.empty() || host.back() != "done") {
    std::cerr << "line count differs or incomplete: host " << host.size() << ", target " << target.size() << "\n";
    return 1;
  }
  long words = 0, identical = 0;
  double worst = 0;
  for (size_t i = 0; i < host.size(); ++i) {
    if (exact) {
      if (host[i] != target[i]) {
        std::cerr << "line " << i << " differs:\n host   " << host[i] << "\n target " << target[i] << "\n";
        return 1;
      }
      continue;
    }
    std::istringstream a(host[i]), b(target[i]);
    std::string ta, tb;
    bool numeric = false;
    while (a >> ta) {
      if (!(b >> tb)) return std::cerr << "line " << i << " shorter on target\n", 1;
      if (ta == "m" || ta == "v" || ta == "s" || ta == "p") numeric = true;
      if (numeric && ta.size() == 8) {
        const uint32_t ua = static_cast<uint32_t>(std::stoul(ta, nullptr, 16));
        const uint32_t ub = static_cast<uint32_t>(std::stoul(tb, nullptr, 16));
        float fa, fb;
        std::memcpy(&fa, &ua, 4);
        std::memcpy(&fb, &ub, 4);
        ++words;
        if (ua == ub) {
          ++identical;
          continue;
        }
        const double rel = std::fabs(double(fa) - double(fb)) / std::fmax(std::fmax(std::fabs(fa), std::fabs(fb)), 1e-30);
        worst = std::fmax(worst, rel);
        if (!(rel <= 1e-6)) {
          std::cerr << "line " << i << ": " << fa << " vs " << fb << " (relative " << rel << ")\n";
          return 1;
        }
      } else if (ta != tb) {
        std::cerr << "line " << i << " differs at '" << ta << "' vs '" << tb << "'\n";
        return 1;
      }
    }
  }
  if (exact) std::cout << host.size() << " lines identical\n";
  else std::cout << identical << "/" << words << " float words bit-identical, worst relative difference " << worst << "\n";
  return 0;
}
