// armeye eval segment-suite --depth-cache: the reconstructed depth written once per scan and read
// back on the next run.
#include <cstdint>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;
using testing::RunCli;

TEST(EvalSegmentSuiteCli, WritesTheReconstructedDepthCacheOnceAndScoresTheSameFromIt) {
  const fs::path dir =
      fs::temp_directory_path() / ("seg_suite_cache_" + std::to_string(::getpid()));
  const fs::path scene = fs::path(ARMEYE_SOURCE_DIR) / "configs/scenes/tabletop/single-box.yaml";
  const fs::path scans = dir / "scans", cache = dir / "cache";
  // Quoted by appends (testing::Quote trips gcc 12's -Wrestrict false positive in this file).
  auto quoted = [](const fs::path& p) {
    std::string q = "'";
    q += p.string();
    q += "'";
    return q;
  };
  auto r = RunCli("sim render " + quoted(scene) + " --out " + quoted(scans / "single-box"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string cmd = "eval segment-suite " + quoted(scans) +
                          " --seeds innermost --methods ch4 --json --depth-cache " + quoted(cache);
  r = RunCli(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path depth = cache / "single-box.f32";
  ASSERT_TRUE(fs::exists(depth));
  ASSERT_TRUE(fs::exists(cache / "single-box.conf.f32"));
  const auto written = fs::last_write_time(depth);
  const auto first = nlohmann::json::parse(r.out);
  r = RunCli(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(fs::last_write_time(depth), written);  // read, not rebuilt
  const auto second = nlohmann::json::parse(r.out);
  EXPECT_EQ(second["objects"][0]["ch4"]["f1"], first["objects"][0]["ch4"]["f1"]);
  EXPECT_EQ(second["objects"][0]["ch4"]["pixels"], first["objects"][0]["ch4"]["pixels"]);
  // A cache of another camera size is an error, not a silent mismatch.
  {
    std::ofstream f(depth, std::ios::binary | std::ios::trunc);
    const std::int32_t wh[2] = {4, 3};
    f.write(reinterpret_cast<const char*>(wh), sizeof wh);
  }
  r = RunCli(cmd);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("depth cache"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace armeye
