#include "armeye/perception/maxflow_grid.hpp"

#include <random>

#include <gtest/gtest.h>

namespace armeye {
namespace {

// Minimum cut cost over all 2^n labellings (tiny grids only).
template <typename Cap>
double BruteForceMinCut(const GridGraph8<Cap>& g) {
  const int n = g.width * g.height;
  double best = 1e300;
  std::vector<std::uint8_t> side(static_cast<std::size_t>(n));
  for (std::uint32_t m = 0; m < (1u << n); ++m) {
    for (int i = 0; i < n; ++i) side[static_cast<std::size_t>(i)] = (m >> i) & 1u;
    best = std::min(best, g.CutCost(side));
  }
  return best;
}

template <typename Cap>
GridGraph8<Cap> RandomGraph(int w, int h, std::uint32_t seed, double zero_fraction) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GridGraph8<Cap> g(w, h);
  auto draw = [&]() -> Cap {
    if (u(rng) < zero_fraction) return Cap(0);
    if constexpr (std::is_integral_v<Cap>) {
      return static_cast<Cap>(1 + rng() % 100);
    } else {
      return static_cast<Cap>(u(rng) * 10.0);
    }
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      g.source_cap[static_cast<std::size_t>(i)] = draw();
      g.sink_cap[static_cast<std::size_t>(i)] = draw();
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        g.arc_cap[static_cast<std::size_t>(i) * 8 + static_cast<std::size_t>(k)] = draw();
      }
    }
  }
  return g;
}

TEST(GridMaxFlow, SolvesTheThesisFourSiteExampleWithCostTwelve) {
  // Thesis table 3.1/3.2 on a 4x1 chain a-b-c-d; label 0 = object = source side.
  GridGraph8<int> g(4, 1);
  const int v0[4] = {7, 4, 5, 2};  // V1(f = 0): paid when on the source side -> sink capacity
  const int v1[4] = {1, 1, 9, 3};  // V1(f = 1): paid on the sink side -> source capacity
  for (int i = 0; i < 4; ++i) {
    g.sink_cap[static_cast<std::size_t>(i)] = v0[i];
    g.source_cap[static_cast<std::size_t>(i)] = v1[i];
  }
  g.AddSymmetric(0, 4, 6);
  g.AddSymmetric(1, 4, 3);
  g.AddSymmetric(2, 4, 2);
  GridMaxFlow<int> solver;
  EXPECT_EQ(solver.Solve(g), 12);
  const std::vector<std::uint8_t> expected = {0, 0, 1, 1};  // labelling (1, 1, 0, 0)
  EXPECT_EQ(solver.SourceSide(), expected);
}

TEST(GridMaxFlow, MatchesBruteForceOnEveryLabellingOfSmallRandomGrids) {
  for (std::uint32_t seed = 1; seed <= 60; ++seed) {
    const int w = 3 + static_cast<int>(seed % 2), h = 3;
    const auto gf = RandomGraph<float>(w, h, seed, 0.3);
    GridMaxFlow<float> sf;
    const double flow = sf.Solve(gf);
    const double best = BruteForceMinCut(gf);
    EXPECT_NEAR(flow, best, 1e-4 * std::max(1.0, best)) << "seed " << seed;
    EXPECT_NEAR(gf.CutCost(sf.SourceSide()), best, 1e-4 * std::max(1.0, best)) << "seed " << seed;

    const auto gi = RandomGraph<std::int32_t>(w, h, seed, 0.3);
    GridMaxFlow<std::int32_t> si;
    EXPECT_EQ(static_cast<double>(si.Solve(gi)), BruteForceMinCut(gi)) << "seed " << seed;
  }
}

TEST(GridMaxFlow, FixesDominantPixelsAndKeepsTheMinimalSourceSideOfEveryMinimumCut) {
  // Integer grids where a third of the pixels are seeds (a terminal larger than all their arcs,
  // as the segmentation's hard constraints): the solver decides them before the search, and
  // its source side must still be the intersection of the source sides of all minimum cuts.
  std::int64_t fixed = 0;
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    const int w = 4, h = 3, n = w * h;
    auto g = RandomGraph<std::int32_t>(w, h, seed, 0.3);
    std::mt19937 rng(seed + 1000);
    for (int i = 0; i < n; ++i) {
      if (rng() % 3 != 0) continue;
      auto& cap = rng() % 2 ? g.source_cap : g.sink_cap;
      cap[static_cast<std::size_t>(i)] += 800 + static_cast<std::int32_t>(rng() % 200);
    }
    double best = 1e300;
    std::vector<std::uint8_t> side(static_cast<std::size_t>(n)), minimal(side.size(), 1);
    for (std::uint32_t m = 0; m < (1u << n); ++m) {
      for (int i = 0; i < n; ++i) side[static_cast<std::size_t>(i)] = (m >> i) & 1u;
      const double c = g.CutCost(side);
      if (c < best) {
        best = c;
        minimal = side;
      } else if (c == best) {
        for (int i = 0; i < n; ++i)
          minimal[static_cast<std::size_t>(i)] &= side[static_cast<std::size_t>(i)];
      }
    }
    GridMaxFlow<std::int32_t> s;
    EXPECT_EQ(static_cast<double>(s.Solve(g)), best) << "seed " << seed;
    EXPECT_EQ(s.SourceSide(), minimal) << "seed " << seed;
    fixed += s.stats().fixed;
  }
  EXPECT_GT(fixed, 40);
}

TEST(GridMaxFlow, FlowEqualsTheCostOfTheReturnedCutOnLargeRandomGrids) {
  for (std::uint32_t seed = 100; seed < 105; ++seed) {
    const auto g = RandomGraph<double>(97, 61, seed, 0.2);
    GridMaxFlow<double> s;
    const double flow = s.Solve(g);
    EXPECT_NEAR(g.CutCost(s.SourceSide()), flow, 1e-9 * flow);
    EXPECT_GT(s.stats().augmentations, 0);
  }
}

TEST(GridMaxFlow, ReusesItsBuffersAcrossSolvesOfDifferentSizes) {
  GridMaxFlow<float> s;
  const auto a = RandomGraph<float>(40, 30, 7, 0.1);
  const auto b = RandomGraph<float>(13, 50, 8, 0.1);
  const double fa = s.Solve(a);
  s.Solve(b);
  EXPECT_EQ(s.SourceSide().size(), 13u * 50u);
  EXPECT_DOUBLE_EQ(s.Solve(a), fa);
}

TEST(GridMaxFlow, ResolveFromThePreviousFlowGivesTheFreshSolvesFlowAndCut) {
  // A sequence of graphs, each a perturbation of the last (capacities raised, lowered below the
  // flow they carry, zeroed) and one unrelated graph: Resolve must match a fresh Solve exactly
  // (integer capacities) and within rounding (double).
  GridMaxFlow<std::int32_t> warm;
  GridMaxFlow<double> warm_d;
  std::mt19937 rng(5);
  auto g = RandomGraph<std::int32_t>(31, 23, 40, 0.2);
  std::int64_t warm_aug = 0, fresh_aug = 0;  // over the perturbation steps
  for (int step = 0; step < 8; ++step) {
    if (step == 5) {
      g = RandomGraph<std::int32_t>(31, 23, 41, 0.2);
    } else if (step > 0) {
      const auto p = RandomGraph<std::int32_t>(31, 23, 50 + step, 0.5);
      for (std::size_t i = 0; i < g.source_cap.size(); ++i) {
        g.source_cap[i] = rng() % 3 == 0 ? p.source_cap[i] : g.source_cap[i];
        g.sink_cap[i] = rng() % 3 == 0 ? p.sink_cap[i] : g.sink_cap[i];
      }
      for (std::size_t i = 0; i < g.arc_cap.size(); ++i) {
        if (rng() % 3 == 0) g.arc_cap[i] = p.arc_cap[i];
      }
    }
    GridGraph8<double> gd(g.width, g.height);
    for (std::size_t i = 0; i < g.source_cap.size(); ++i) {
      gd.source_cap[i] = 0.37 * g.source_cap[i];
      gd.sink_cap[i] = 0.37 * g.sink_cap[i];
    }
    for (std::size_t i = 0; i < g.arc_cap.size(); ++i) gd.arc_cap[i] = 0.37 * g.arc_cap[i];
    GridMaxFlow<std::int32_t> fresh;
    GridMaxFlow<double> fresh_d;
    EXPECT_EQ(warm.Resolve(g), fresh.Solve(g)) << "step " << step;
    EXPECT_EQ(warm.SourceSide(), fresh.SourceSide()) << "step " << step;
    const double f = fresh_d.Solve(gd);
    EXPECT_NEAR(warm_d.Resolve(gd), f, 1e-9 * f) << "step " << step;
    EXPECT_EQ(warm_d.SourceSide(), fresh_d.SourceSide()) << "step " << step;
    if (step > 0 && step != 5) {
      warm_aug += warm.stats().augmentations;
      fresh_aug += fresh.stats().augmentations;
    }
  }
  EXPECT_LT(warm_aug, fresh_aug);
  // An invalid graph is refused and the next Resolve starts over correctly.
  auto bad = g;
  bad.sink_cap[7] = -1;
  EXPECT_THROW(warm.Resolve(bad), std::invalid_argument);
  GridMaxFlow<std::int32_t> fresh;
  EXPECT_EQ(warm.Resolve(g), fresh.Solve(g));
  EXPECT_EQ(warm.SourceSide(), fresh.SourceSide());
}

TEST(GridMaxFlow, PutsIsolatedPixelsOnTheSinkSide) {
  GridGraph8<float> g(5, 5);
  g.source_cap[12] = 3.0f;  // centre pixel tied to the source only
  GridMaxFlow<float> s;
  EXPECT_EQ(s.Solve(g), 0.0);
  EXPECT_EQ(s.SourceSide()[12], 1);
  EXPECT_EQ(s.SourceSide()[0], 0);
}

TEST(GridGraph8, RejectsAnArcLeavingTheGrid) {
  GridGraph8<float> g(4, 4);
  g.arc_cap[0 * 8 + 0] = 1.0f;  // pixel (0, 0) toward (-1, -1)
  std::string error;
  EXPECT_FALSE(g.IsValid(&error));
  EXPECT_NE(error.find("leaves the grid"), std::string::npos) << error;
  GridMaxFlow<float> s;
  EXPECT_THROW(s.Solve(g), std::invalid_argument);
}

TEST(GridGraph8, RejectsNegativeAndNonFiniteCapacities) {
  GridGraph8<float> g(4, 4);
  g.sink_cap[5] = -1.0f;
  std::string error;
  EXPECT_FALSE(g.IsValid(&error));
  EXPECT_NE(error.find("(1, 1)"), std::string::npos) << error;
  g.sink_cap[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(g.IsValid(&error));
  GridMaxFlow<float> s;
  EXPECT_THROW(s.Solve(g), std::invalid_argument);
  GridGraph8<float> bad;
  bad.width = 3;
  bad.height = 3;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THROW(s.Solve(bad), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
