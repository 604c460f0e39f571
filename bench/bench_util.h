// Small helpers shared by the benchmark programs.
#pragma once

#include <sys/resource.h>

namespace meshcap::bench {

// Peak resident memory of this process so far, MiB (Linux reports ru_maxrss in KiB).
inline double PeakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

}  // namespace meshcap::bench
