// Segmentation benchmarks: armeye's grid max-flow against Boykov-Kolmogorov's libmaxflow (the
// GPL peer, linked into armeye_bench only) on the same graphs, in pairs named
// maxflow_armeye/<case> and maxflow_bk/<case>. Each iteration goes from the capacity arrays to
// the cut: the peer builds its adjacency lists (add_node/add_tweights/add_edge, memory kept by
// Graph::reset) and solves; ours copies the capacities into its padded grid and solves.
#include <benchmark/benchmark.h>

#include "../tests/seg_bk_peer.hpp"
#include "armeye/perception/maxflow_grid.hpp"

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

const bool kRegistered = [] {
  for (int c = 0; c < static_cast<int>(std::size(kSyntheticCases)); ++c) {
    const std::string name = kSyntheticCases[c].name;
    benchmark::RegisterBenchmark(("maxflow_armeye/" + name).c_str(), BM_MaxflowArmeye, c)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("maxflow_bk/" + name).c_str(), BM_MaxflowBk, c)
        ->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
}  // namespace armeye
