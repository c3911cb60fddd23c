// Segmentation benchmarks: armeye's grid max-flow against Boykov-Kolmogorov's libmaxflow (the
// GPL peer, linked into armeye_bench only) on the same graphs, in pairs named
// maxflow_armeye/<case> and maxflow_bk/<case>. Each iteration goes from the capacity arrays to
// the cut: the peer builds its adjacency lists (add_node/add_tweights/add_edge, memory kept by
// Graph::reset) and solves; ours copies the capacities into its padded grid and solves.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "../tests/seg_bk_peer.hpp"
#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/maxflow_grid.hpp"
#include "armeye/perception/segment.hpp"

namespace armeye {
namespace {

struct MaxflowCase {
  const char* name;
  int objects;
  float lambda;
  float noise;
};

constexpr MaxflowCase kSyntheticCases[] = {
    {"synthetic_1obj_smooth", 1, 2.0f, 0.03f},
    {"synthetic_3obj_noisy", 3, 2.0f, 0.08f},
    {"synthetic_6obj_strong", 6, 8.0f, 0.05f},
    {"synthetic_4obj_weak", 4, 0.5f, 0.06f},
};

const GridGraph8<float>& SyntheticGraph(int c) {
  static std::vector<GridGraph8<float>> graphs = [] {
    std::vector<GridGraph8<float>> g;
    std::uint32_t seed = 11;
    for (const MaxflowCase& mc : kSyntheticCases) {
      g.push_back(
          testing::SegmentationLikeGraph(656, 491, seed++, mc.objects, mc.lambda, mc.noise));
    }
    return g;
  }();
  return graphs[static_cast<std::size_t>(c)];
}

void BM_MaxflowArmeye(benchmark::State& state, int c) {
  const GridGraph8<float>& g = SyntheticGraph(c);
  GridMaxFlow<float> solver;
  solver.Solve(g);  // warm: buffers allocated and touched once, as in a running pipeline
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver.Solve(g));
  }
  state.counters["cut"] = g.CutCost(solver.SourceSide());
}

void BM_MaxflowBk(benchmark::State& state, int c) {
  const GridGraph8<float>& g = SyntheticGraph(c);
  std::vector<std::uint8_t> side;
  testing::BkPeer<float> peer;
  peer.Solve(g, &side);  // warm: graph memory allocated and touched once
  for (auto _ : state) {
    benchmark::DoNotOptimize(peer.Solve(g, &side));
  }
  state.counters["cut"] = g.CutCost(side);
}

// --- Segmentation graphs of real scenes --------------------------------------------------------
// Inputs: the nine real RGB-D frames of ../shared/data/uois-tabletop-rgbd, and, when
// ARMEYE_SEG_SUITE names a folder of rendered tabletop scans (armeye sim render-suite), every
// scan in it with depth reconstructed once by ReconstructDepth (fast). For each scene: the whole
// pipeline (segment_pipeline/<scene>) and the max-flow pair on the graph of its largest object
// (maxflow_armeye/<scene> vs maxflow_bk/<scene>).
struct RealScene {
  std::string name;
  std::filesystem::path path;  // an RGB-D frame (rgb_000k.png) or a scan folder
  bool loaded = false;
  SegmentInput input;
  GridGraph8<float> graph;
};

// The list is cheap (file names); a scene is loaded on its first benchmark only, so other
// areas' benchmark runs do not pay for it.
std::vector<RealScene>& RealScenes() {
  static std::vector<RealScene> scenes = [] {
    namespace fs = std::filesystem;
    std::vector<RealScene> out;
    const fs::path uois = fs::path(ARMEYE_SHARED_DATA_DIR) / "uois-tabletop-rgbd";
    for (int i = 0; i < 9; ++i) {
      const fs::path rgb = uois / ("rgb_000" + std::to_string(i) + ".png");
      if (fs::exists(rgb)) out.push_back({"uois_" + std::to_string(i), rgb, false, {}, {}});
    }
    if (const char* suite = std::getenv("ARMEYE_SEG_SUITE")) {
      std::vector<fs::path> dirs;
      for (const auto& e : fs::directory_iterator(suite)) {
        if (fs::exists(e.path() / "scan.yaml")) dirs.push_back(e.path());
      }
      std::sort(dirs.begin(), dirs.end());
      for (const fs::path& d : dirs) out.push_back({d.filename().string(), d, false, {}, {}});
    }
    return out;
  }();
  return scenes;
}

const RealScene& LoadedScene(std::size_t i) {
  RealScene& s = RealScenes()[i];
  if (s.loaded) return s;
  SegmentInput& in = s.input;
  if (s.path.extension() == ".png") {
    std::string depth = s.path.filename().string();
    depth.replace(0, 3, "depth");
    in.image = ReadImage8(s.path);
    in.depth_m = ReadDepthPng(s.path.parent_path() / depth, 0.001);
    in.camera.width = 640;  // ../shared/data/uois-tabletop-rgbd/camera.yaml
    in.camera.height = 480;
    in.camera.fx = 612.937;
    in.camera.fy = 613.173;
    in.camera.cx = 322.549;
    in.camera.cy = 248.158;
  } else {
    const Scan scan = ReadScan(s.path);
    const DepthResult depth = ReconstructDepth(scan);
    in.image = scan.ReferenceAppearance();
    in.depth_m = depth.depth_m;
    in.confidence = depth.confidence;
    in.camera = depth.camera;
    in.T_base_camera = scan.ref().T_base_camera;
  }
  const SegmentParams params;
  const ScenePreparation prep = PrepareScene(in, params);
  if (!prep.objects.empty()) {
    const auto it = std::max_element(
        prep.objects.begin(), prep.objects.end(),
        [](const ObjectProblem& a, const ObjectProblem& b) { return a.roi.area() < b.roi.area(); });
    s.graph = it->BuildGraph(params.T, params.nu);
  } else {
    s.graph = GridGraph8<float>(1, 1);
  }
  s.loaded = true;
  return s;
}

// segment_pipeline/<scene>: the defaults (supporting-plane seeds); segment_pipeline_contours/
// <scene>: the thesis' contour seeds (SeedMethod::kContours, min_object_px 0), the before case.
void BM_SegmentPipelineWith(benchmark::State& state, std::size_t i, bool contours) {
  const RealScene& s = LoadedScene(i);
  SegmentParams params;
  if (contours) {
    params.seed_method = SeedMethod::kContours;
    params.min_object_px = 0;
  }
  std::size_t objects = 0;
  for (auto _ : state) {
    const SegmentResult r = Segment(s.input, params);
    objects = r.objects.size();
    benchmark::DoNotOptimize(r.labels.data);
  }
  state.counters["objects"] = static_cast<double>(objects);
  state.counters["pixels"] = static_cast<double>(s.input.image.total());
}

void BM_SegmentPipeline(benchmark::State& state, std::size_t i) {
  BM_SegmentPipelineWith(state, i, false);
}
void BM_SegmentPipelineContours(benchmark::State& state, std::size_t i) {
  BM_SegmentPipelineWith(state, i, true);
}

void BM_MaxflowArmeyeReal(benchmark::State& state, std::size_t i) {
  const GridGraph8<float>& g = LoadedScene(i).graph;
  GridMaxFlow<float> solver;
  solver.Solve(g);
  for (auto _ : state) benchmark::DoNotOptimize(solver.Solve(g));
  state.counters["cut"] = g.CutCost(solver.SourceSide());
  state.counters["nodes"] = static_cast<double>(g.width * g.height);
  state.counters["augmentations"] = static_cast<double>(solver.stats().augmentations);
  state.counters["growth_steps"] = static_cast<double>(solver.stats().growth_steps);
  state.counters["orphans"] = static_cast<double>(solver.stats().orphans);
  state.counters["path_arcs"] = static_cast<double>(solver.stats().path_arcs);
  state.counters["adopt_steps"] = static_cast<double>(solver.stats().adopt_steps);
  state.counters["fixed"] = static_cast<double>(solver.stats().fixed);
}

void BM_MaxflowBkReal(benchmark::State& state, std::size_t i) {
  const GridGraph8<float>& g = LoadedScene(i).graph;
  std::vector<std::uint8_t> side;
  testing::BkPeer<float> peer;
  peer.Solve(g, &side);
  for (auto _ : state) benchmark::DoNotOptimize(peer.Solve(g, &side));
  state.counters["cut"] = g.CutCost(side);
  state.counters["nodes"] = static_cast<double>(g.width * g.height);
}

const bool kRegistered = [] {
  for (int c = 0; c < static_cast<int>(std::size(kSyntheticCases)); ++c) {
    const std::string name = kSyntheticCases[c].name;
    benchmark::RegisterBenchmark(("maxflow_armeye/" + name).c_str(), BM_MaxflowArmeye, c)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("maxflow_bk/" + name).c_str(), BM_MaxflowBk, c)
        ->Unit(benchmark::kMillisecond);
  }
  for (std::size_t i = 0; i < RealScenes().size(); ++i) {
    const std::string& name = RealScenes()[i].name;
    benchmark::RegisterBenchmark(("maxflow_armeye/" + name).c_str(), BM_MaxflowArmeyeReal, i)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("maxflow_bk/" + name).c_str(), BM_MaxflowBkReal, i)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("segment_pipeline/" + name).c_str(), BM_SegmentPipeline, i)
        ->Unit(benchmark::kMillisecond)
        ->MeasureProcessCPUTime();
    benchmark::RegisterBenchmark(("segment_pipeline_contours/" + name).c_str(),
                                 BM_SegmentPipelineContours, i)
        ->Unit(benchmark::kMillisecond)
        ->MeasureProcessCPUTime();
  }
  return true;
}();

}  // namespace
}  // namespace armeye
