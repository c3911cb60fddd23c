// One-click segmentation benchmarks (thesis chapter 4, table 4.1): every object of a rendered
// tabletop scene (configs/scenes/tabletop/clutter-1.yaml, reconstructed depth), clicked at its
// innermost pixel, segmented by each method in the same run: seg_oneclick/ch4 (normals, models,
// distance metric learning and the iterated cuts all included), seg_oneclick/ch3 and
// seg_oneclick/bk2010 as peers. The counter s_per_object is the wall time per object (real time:
// parts of SegmentAtPixel run on both cores), t_<stage> the wall seconds per object of each stage.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <string>

#include <opencv2/imgproc.hpp>

#include "armeye/perception/depth.hpp"
#include "armeye/perception/segment_oneclick.hpp"
#include "armeye/sim/render.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye {
namespace {

struct OneClickScene {
  SegmentInput input;
  std::vector<cv::Point> seeds;  // innermost pixel of every true object
};

const OneClickScene& Scene() {
  static const OneClickScene s = [] {
    OneClickScene out;
    const auto path =
        std::filesystem::path(ARMEYE_SOURCE_DIR) / "configs/scenes/tabletop/clutter-1.yaml";
    const Scan scan = sim::RenderScan(sim::LoadSceneFile(path));
    const DepthResult d = ReconstructDepth(scan);
    out.input.image = scan.ReferenceAppearance();
    out.input.depth_m = d.depth_m;
    out.input.camera = d.camera;
    out.input.T_base_camera = scan.ref().T_base_camera;
    double max_id = 0;
    cv::minMaxLoc(scan.gt.labels, nullptr, &max_id);
    for (int id = 1; id <= static_cast<int>(max_id); ++id) {
      cv::Mat m;
      cv::copyMakeBorder(scan.gt.labels == id, m, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
      if (cv::countNonZero(m) == 0) continue;
      cv::Mat dist;
      cv::distanceTransform(m, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
      cv::Point at;
      cv::minMaxLoc(dist, nullptr, nullptr, nullptr, &at);
      out.seeds.emplace_back(at.x - 1, at.y - 1);
    }
    return out;
  }();
  return s;
}

void BM_OneClick(benchmark::State& state, OneClickMethod method) {
  const OneClickScene& s = Scene();
  OneClickOptions o;
  o.method = method;
  std::map<std::string, double> stage_s;  // stage -> seconds summed over every call
  for (auto _ : state) {
    for (const cv::Point& p : s.seeds) {
      const OneClickResult r = SegmentAtPixel(s.input, p.x, p.y, o);
      benchmark::DoNotOptimize(r.pixels);
      for (const auto& [stage, sec] : r.timings_s) stage_s[stage] += sec;
    }
  }
  const auto objects = static_cast<double>(s.seeds.size());
  state.counters["objects"] = objects;
  // Wall seconds per object of each stage (SegmentAtPixel's timings), as counters "t_<stage>".
  const double calls = objects * static_cast<double>(state.iterations());
  for (const auto& [stage, sec] : stage_s) state.counters["t_" + stage] = sec / calls;
  state.counters["s_per_object"] =
      benchmark::Counter(objects * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK_CAPTURE(BM_OneClick, ch4, OneClickMethod::kChapter4)
    ->Name("seg_oneclick/ch4")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneClick, ch3, OneClickMethod::kChapter3)
    ->Name("seg_oneclick/ch3")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneClick, bk2010, OneClickMethod::kBk2010)
    ->Name("seg_oneclick/bk2010")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();

}  // namespace
}  // namespace armeye
