// armeye's grid max-flow against Boykov-Kolmogorov's libmaxflow (the peer): the same cut value
// to 1e-6 relative on random and segmentation-like graphs.
#include <random>

#include <gtest/gtest.h>

#include "armeye/perception/maxflow_grid.hpp"
#include "seg_bk_peer.hpp"

namespace armeye {
namespace {

template <typename Cap>
GridGraph8<Cap> Random(int w, int h, std::uint32_t seed, double zero_fraction, double scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GridGraph8<Cap> g(w, h);
  auto draw = [&]() -> Cap {
    if (u(rng) < zero_fraction) return Cap(0);
    return static_cast<Cap>(std::is_integral_v<Cap> ? 1 + std::floor(u(rng) * scale)
                                                    : u(rng) * scale);
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * w + x);
      g.source_cap[i] = draw();
      g.sink_cap[i] = draw();
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx >= 0 && ny >= 0 && nx < w && ny < h) g.arc_cap[i * 8 + k] = draw();
      }
    }
  }
  return g;
}

template <typename Cap>
void ExpectSameCutAsBk(const GridGraph8<Cap>& g, const std::string& what) {
  GridMaxFlow<Cap> ours;
  const double flow = static_cast<double>(ours.Solve(g));
  std::vector<std::uint8_t> bk_side;
  const double bk_flow = testing::BkMaxFlow(g, &bk_side);
  const double ours_cut = g.CutCost(ours.SourceSide());
  const double bk_cut = g.CutCost(bk_side);
  const double tol = 1e-6 * std::max(1.0, std::abs(bk_cut));
  EXPECT_NEAR(ours_cut, bk_cut, tol) << what;
  // libmaxflow accumulates its flow in Cap (float loses digits on 3e5-node graphs), so its flow
  // value is compared only where that accumulation is exact.
  if constexpr (!std::is_same_v<Cap, float>) {
    EXPECT_NEAR(flow, bk_flow, tol) << what;
  }
  EXPECT_NEAR(flow, ours_cut, tol) << what;
}

TEST(SegMaxFlow, HasTheSameCutValueAsBkOnRandomFloatGrids) {
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    const int w = 20 + static_cast<int>(seed * 7 % 60), h = 15 + static_cast<int>(seed * 11 % 50);
    ExpectSameCutAsBk(Random<float>(w, h, seed, seed % 3 * 0.25, 10.0),
                      "seed " + std::to_string(seed));
  }
}

TEST(SegMaxFlow, HasTheSameCutValueAsBkOnRandomIntegerAndDoubleGrids) {
  for (std::uint32_t seed = 20; seed <= 26; ++seed) {
    ExpectSameCutAsBk(Random<std::int32_t>(64, 48, seed, 0.3, 1000.0),
                      "int seed " + std::to_string(seed));
    ExpectSameCutAsBk(Random<double>(64, 48, seed, 0.1, 1.0),
                      "double seed " + std::to_string(seed));
  }
}

TEST(SegMaxFlow, HasTheSameCutValueAsBkOnSegmentationLikeGraphs) {
  int k = 0;
  for (const int objects : {1, 3, 6}) {
    for (const float lambda : {0.5f, 2.0f, 8.0f}) {
      const std::uint32_t seed = static_cast<std::uint32_t>(100 + k++);
      ExpectSameCutAsBk(testing::SegmentationLikeGraph(200, 150, seed, objects, lambda, 0.05f),
                        "objects " + std::to_string(objects) + " lambda " + std::to_string(lambda));
    }
  }
}

TEST(SegMaxFlow, HasTheSameCutValueAsBkOnAFullSizeScanGraph) {
  ExpectSameCutAsBk(testing::SegmentationLikeGraph(656, 491, 7, 4, 2.0f, 0.06f), "656x491");
}

}  // namespace
}  // namespace armeye
