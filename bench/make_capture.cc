// meshcap_bench_capture: a capture of the size a benchmark needs, made from an existing one
// (bench/scaled_capture.h): frames resized, the sequence extended by ping-pong, a camera subset.
//
//   meshcap_bench_capture SOURCE OUT [--size PX] [--frames N] [--cameras 0,2,4,6]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "scaled_capture.h"

int main(int argc, char** argv) {
  using namespace meshcap::bench;
  std::string source, out;
  ScaledCaptureOptions options;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      const bool has_value = i + 1 < argc;
      if (arg == "--size" && has_value)
        options.size = std::atoi(argv[++i]);
      else if (arg == "--frames" && has_value)
        options.frames = std::atoi(argv[++i]);
      else if (arg == "--cameras" && has_value)
        options.cameras = ParseIndexList(argv[++i]);
      else if (arg.rfind("--", 0) == 0)
        throw std::invalid_argument("unknown option " + arg);
      else if (source.empty())
        source = arg;
      else if (out.empty())
        out = arg;
      else
        throw std::invalid_argument("unexpected argument " + arg);
    }
    if (source.empty() || out.empty()) {
      std::fprintf(stderr,
                   "usage: meshcap_bench_capture SOURCE OUT [--size PX] [--frames N] "
                   "[--cameras 0,2,4,6]\n");
      return 2;
    }
    if (options.size < 0 || options.frames < 0)
      throw std::invalid_argument("--size and --frames must be positive");
    WriteScaledCapture(source, out, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "meshcap_bench_capture: %s\n", e.what());
    return 2;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
