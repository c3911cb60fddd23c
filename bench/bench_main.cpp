// armeye_bench's main: the process runs with the allocator set-up armeyed and the CLI use
// (armeye/core/heap.hpp), so the figures are the deployed ones. `--default_allocator` keeps glibc's
// defaults instead, to measure what that set-up is worth.
#include <cstring>
#include <iostream>

#include <benchmark/benchmark.h>

#include "armeye/core/heap.hpp"

int main(int argc, char** argv) {
  bool default_allocator = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--default_allocator") == 0) {
      default_allocator = true;
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  const bool retained = !default_allocator && armeye::RetainHeapForReuse();
  benchmark::AddCustomContext("armeye_allocator", retained ? "retained heap" : "glibc default");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
