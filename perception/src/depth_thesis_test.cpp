// The thesis recipe (TV-L1 + eqs. 2.2-2.5 + 5x5xN median) on a synthetic scan with exact depth.
#include <cmath>

#include <gtest/gtest.h>

#include "armeye/perception/depth.hpp"
#include "depth_testing.hpp"

namespace armeye {
namespace {

TEST(ThesisDepth, RecoversAFrontoParallelPlane) {
  const PinholeCamera cam = depth_testing::ThesisCamera(0.25);
  const Scan s = depth_testing::RenderScan(
      {depth_testing::FrontoParallel(0.5, 0.004)}, cam,
      depth_testing::LinePoses(5, 0.01, Eigen::Isometry3d::Identity()), 2);
  DepthOptions o;
  o.method = DepthMethod::kThesis;
  const DepthResult r = ReconstructDepth(s, o);
  EXPECT_EQ(r.method, DepthMethod::kThesis);
  int n = 0, good = 0;
  for (int y = 10; y < r.depth_m.rows - 10; ++y)
    for (int x = 20; x < r.depth_m.cols - 20; ++x) {
      ++n;
      const float z = r.depth_m.at<float>(y, x);
      good += std::isfinite(z) && std::abs(z - 0.5f) < 0.005f ? 1 : 0;
    }
  EXPECT_GT(static_cast<double>(good) / n, 0.9);
  bool has_median = false;
  for (const DepthStageTiming& t : r.timings) has_median |= t.stage == "median";
  EXPECT_TRUE(has_median);
}

}  // namespace
}  // namespace armeye
