// Handle localization after depth (thesis 2.3, steps 1-4) on a 656x491 cloud: the thesis' camera
// (fx = 1616 px) 0.5 m from a door with a lever and a wall edge, 1 mm depth noise.
// Target: FindHandle <= 20 ms. Peers in the same run: the thesis-only settings, and exact
// (unbinned) eq. 2.11 mean shift from 20 seeds, for the per-seed cost of the direct method.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "../perception/src/handle_test_scene.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/handle.hpp"
#include "armeye/perception/handle_steps.hpp"
#include "armeye/sim/render.hpp"
#include "armeye/sim/scene.hpp"

namespace {

using namespace armeye;

struct Fixture {
  cv::Mat points;
  Eigen::Vector3d camera;
  std::vector<Eigen::Vector2f> xy;
  std::vector<float> offsets;
  cv::Mat cluster_ids;
};

const Fixture& Get() {
  static const Fixture f = [] {
    Fixture f;
    test_scene::DoorSceneParams p;
    p.width = 656;
    p.height = 491;
    p.fx = 1616;
    const test_scene::DoorScene scene = test_scene::MakeDoorScene(p);
    f.points = DepthToPointsBase(scene.RenderDepth(0.001), scene.camera, scene.T_base_camera);
    f.camera = scene.T_base_camera.translation();
    const HandleResult r = FindHandle(f.points, f.camera);
    f.cluster_ids = r.cluster_ids;
    for (int v = 0; v < f.points.rows; ++v)
      for (int u = 0; u < f.points.cols; ++u) {
        const cv::Vec3f q = f.points.at<cv::Vec3f>(v, u);
        if (!std::isfinite(q[0])) continue;
        f.xy.emplace_back(q[0], q[1]);
        f.offsets.push_back(static_cast<float>(r.door_normal_base.x() * q[0] +
                                               r.door_normal_base.y() * q[1] - r.door_offset_m));
      }
    return f;
  }();
  return f;
}

// The last result's status and per-step wall times as counters.
void ReportSteps(benchmark::State& state, const HandleResult& r) {
  state.counters["found"] = r.found() ? 1 : 0;
  state.counters["door_ms"] = r.timings.door_ms;
  state.counters["mean_shift_ms"] = r.timings.mean_shift_ms;
  state.counters["components_ms"] = r.timings.components_ms;
  state.counters["box_ms"] = r.timings.box_ms;
}

void BM_FindHandle_656x491(benchmark::State& state) {
  const Fixture& f = Get();
  HandleResult r;
  for (auto _ : state) {
    r = FindHandle(f.points, f.camera);
    benchmark::DoNotOptimize(r.box);
  }
  ReportSteps(state, r);
}
BENCHMARK(BM_FindHandle_656x491)->Unit(benchmark::kMillisecond);

// The daemon's path: one HandleFinder reused, so buffers and result images are not reallocated.
void BM_HandleFinderReused_656x491(benchmark::State& state) {
  const Fixture& f = Get();
  HandleFinder finder;
  HandleResult r;
  for (auto _ : state) {
    finder.Find(f.points, f.camera, &r);
    benchmark::DoNotOptimize(r.box);
  }
  ReportSteps(state, r);
}
BENCHMARK(BM_HandleFinderReused_656x491)->Unit(benchmark::kMillisecond);

void BM_FindHandleThesisOptions_656x491(benchmark::State& state) {
  const Fixture& f = Get();
  const HandleOptions thesis = HandleOptions::Thesis();
  for (auto _ : state) benchmark::DoNotOptimize(FindHandle(f.points, f.camera, thesis).box);
}
BENCHMARK(BM_FindHandleThesisOptions_656x491)->Unit(benchmark::kMillisecond);

void BM_FitDoorLine(benchmark::State& state) {
  const Fixture& f = Get();
  DoorLine line;
  for (auto _ : state) benchmark::DoNotOptimize(FitDoorLine(f.xy, DoorLineOptions{}, &line));
  state.counters["iterations"] = line.iterations;
}
BENCHMARK(BM_FitDoorLine)->Unit(benchmark::kMillisecond);

void BM_MeanShift1D_1000Seeds(benchmark::State& state) {
  const Fixture& f = Get();
  MeanShiftResult r;
  for (auto _ : state) {
    r = MeanShift1D(f.offsets, MeanShiftOptions{});
    benchmark::DoNotOptimize(r.modes_m);
  }
  state.counters["modes"] = static_cast<double>(r.modes_m.size());
  state.counters["individual"] = r.n_individual;
}
BENCHMARK(BM_MeanShift1D_1000Seeds)->Unit(benchmark::kMillisecond);

// The direct method: eq. 2.11 over every point until convergence, from 20 evenly spaced seeds
// (no point assignment). Per seed it is what the thesis' Matlab did 1000 times.
void BM_MeanShiftExact_20Seeds(benchmark::State& state) {
  const Fixture& f = Get();
  std::vector<float> sorted = f.offsets;
  std::sort(sorted.begin(), sorted.end());
  const double h = 0.01;
  for (auto _ : state) {
    double sum_modes = 0;
    for (int s = 0; s < 20; ++s) {
      double y = sorted[static_cast<std::size_t>((s + 0.5) * sorted.size() / 20)];
      for (int it = 0; it < 100; ++it) {
        double num = 0, den = 0;
        for (float x : sorted) {
          const double w = std::exp(-(y - x) * (y - x) / (h * h));
          num += w * x;
          den += w;
        }
        const double next = num / den;
        if (std::fabs(next - y) < 1e-7) break;
        y = next;
      }
      sum_modes += y;
    }
    benchmark::DoNotOptimize(sum_modes);
  }
  state.counters["seeds"] = 20;
}
BENCHMARK(BM_MeanShiftExact_20Seeds)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_LabelClusterComponents(benchmark::State& state) {
  const Fixture& f = Get();
  cv::Mat comp;
  std::vector<ComponentStats> stats;
  for (auto _ : state)
    benchmark::DoNotOptimize(LabelClusterComponents(f.cluster_ids, &comp, &stats));
}
BENCHMARK(BM_LabelClusterComponents)->Unit(benchmark::kMillisecond);

// The CLI's and the daemon's path on a simulated door scan: configs/scenes/door/paint-lever-lock
// (untextured paint, a lever with a lock; 17 frames) reconstructed once by the default method,
// then steps 1-4 with the depth's confidence and the door line refined against the scan's images
// (HandleOptions::door_views), beside the same without the images and the thesis' settings.
//
//   build/release/bench/armeye_bench --benchmark_filter=HandleOnScan
struct ScanFixture {
  Scan scan;
  cv::Mat points, confidence;
};

const ScanFixture& GetScan() {
  static const ScanFixture f = [] {
    ScanFixture f;
    f.scan = sim::RenderScan(sim::LoadSceneFile(std::string(ARMEYE_SOURCE_DIR) +
                                                "/configs/scenes/door/paint-lever-lock.yaml"));
    const DepthResult d = ReconstructDepth(f.scan);
    f.points = d.points_base;
    f.confidence = d.confidence;
    return f;
  }();
  return f;
}

void RunOnScan(benchmark::State& state, const HandleOptions& options, bool views) {
  const ScanFixture& f = GetScan();
  HandleFinder finder(options);
  HandleResult r;
  const Eigen::Vector3d camera = f.scan.ref().T_base_camera.translation();
  for (auto _ : state) {
    finder.Find(f.points, camera, &r, f.confidence, views ? &f.scan : nullptr);
    benchmark::DoNotOptimize(r.box);
  }
  ReportSteps(state, r);
  state.counters["view_refined"] = r.confidence.door_views.refined ? 1 : 0;
  if (f.scan.gt.handle)
    state.counters["normal_err_deg"] =
        std::acos(std::min(1.0, std::fabs(r.door_normal_base.dot(
                                    f.scan.gt.handle->box.axes.row(2).transpose())))) *
        180.0 / M_PI;
}

void BM_HandleOnScan_WithViews(benchmark::State& state) {
  RunOnScan(state, HandleOptions{}, true);
}
BENCHMARK(BM_HandleOnScan_WithViews)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_HandleOnScan_CloudOnly(benchmark::State& state) {
  RunOnScan(state, HandleOptions{}, false);
}
BENCHMARK(BM_HandleOnScan_CloudOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

// The refinement alone, from the line the cloud gives (steps 1 without it).
void BM_RefineDoorLineInViews(benchmark::State& state) {
  const ScanFixture& f = GetScan();
  HandleOptions cloud_only;
  cloud_only.door_views.enabled = false;
  const HandleResult r =
      FindHandle(f.points, f.scan.ref().T_base_camera.translation(), cloud_only, f.confidence);
  DoorLine start;
  start.normal = r.door_normal_base.head<2>();
  start.point_m = r.door_offset_m * start.normal;
  start.residual_sigma_m = r.confidence.door_noise_m;
  DoorViewRefinement info;
  for (auto _ : state) {
    DoorLine line = start;
    info = RefineDoorLineInViews(f.points, f.scan, DoorViewOptions{}, &line);
    benchmark::DoNotOptimize(line);
  }
  state.counters["refined"] = info.refined ? 1 : 0;
  state.counters["pixels"] = info.n_pixels;
  state.counters["points"] = info.n_points;
}
BENCHMARK(BM_RefineDoorLineInViews)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_HandleOnScan_ThesisOptions(benchmark::State& state) {
  RunOnScan(state, HandleOptions::Thesis(), false);
}
BENCHMARK(BM_HandleOnScan_ThesisOptions)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
