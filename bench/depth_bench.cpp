// Depth from posed images: the default method against the thesis recipe on the same 17-frame
// 656x491 scan (the arm's line of poses 1 cm apart, a projector-like texture on a step and a
// slanted plane at 0.45-0.6 m), plus the default on a real 5-frame HoloLens scan.
//
//   build/release/bench/armeye_bench --benchmark_filter=depth
//
// Wall time (UseRealTime) with OpenCV's default threads (all cores). peak_rss_MB is the
// process's peak resident size after the case (getrusage), so run the fast case first or alone
// to read its memory: --benchmark_filter=depth_fast/17. minor_faults is the page faults per
// reconstruction (compare with --default_allocator).
#include <sys/resource.h>

#include <filesystem>

#include <benchmark/benchmark.h>

#include "../perception/src/depth_testing.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"

namespace {

const armeye::Scan& SeventeenFrameScan() {
  static const armeye::Scan scan = [] {
    using armeye::depth_testing::Patch;
    Patch back = armeye::depth_testing::FrontoParallel(0.6, 0.002, 1);
    Patch slant;
    slant.origin = Eigen::Vector3d(-0.07, 0.0, 0.5);
    slant.e1 = Eigen::Vector3d(std::cos(0.5), 0.0, std::sin(0.5));
    slant.half_u_m = 0.06;
    slant.half_v_m = 0.08;
    slant.cell_m = 0.002;
    slant.seed = 2;
    Patch front = armeye::depth_testing::FrontoParallel(0.45, 0.002, 3);
    front.origin.x() = 0.07;
    front.half_u_m = 0.04;
    front.half_v_m = 0.05;
    return armeye::depth_testing::RenderScan(
        {back, slant, front}, armeye::depth_testing::ThesisCamera(),
        armeye::depth_testing::LinePoses(17, 0.01, Eigen::Isometry3d::Identity()), 8);
  }();
  return scan;
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

void Run(benchmark::State& state, const armeye::Scan& scan, armeye::DepthMethod method) {
  armeye::DepthOptions o;
  o.method = method;
  double valid = 0.0;
  const long faults_before = MinorFaults();
  for (auto _ : state) {
    const armeye::DepthResult r = armeye::ReconstructDepth(scan, o);
    valid = r.valid_fraction;
    benchmark::DoNotOptimize(r.depth_m.data);
  }
  state.counters["valid_fraction"] = valid;
  // Page faults per reconstruction: what the allocator set-up (core/heap.hpp) saves.
  state.counters["minor_faults"] = benchmark::Counter(
      static_cast<double>(MinorFaults() - faults_before), benchmark::Counter::kAvgIterations);
  state.counters["peak_rss_MB"] = PeakRssMb();
}

void BM_DepthFast17(benchmark::State& state) {
  Run(state, SeventeenFrameScan(), armeye::DepthMethod::kFast);
}
void BM_DepthThesis17(benchmark::State& state) {
  Run(state, SeventeenFrameScan(), armeye::DepthMethod::kThesis);
}
void BM_DepthFastHoloLens(benchmark::State& state) {
  const std::filesystem::path dir =
      std::filesystem::path(ARMEYE_SHARED_DATA_DIR) / "holo-000-dev/scans/ref030";
  if (!std::filesystem::exists(dir)) {
    state.SkipWithError("shared HoloLens scan not found");
    return;
  }
  static const armeye::Scan scan = armeye::ReadScan(dir);
  Run(state, scan, armeye::DepthMethod::kFast);
}

}  // namespace

BENCHMARK(BM_DepthFast17)
    ->Name("depth_fast/17x656x491")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
BENCHMARK(BM_DepthThesis17)
    ->Name("depth_thesis/17x656x491")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK(BM_DepthFastHoloLens)
    ->Name("depth_fast/holo_ref030_5x540x360")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);
