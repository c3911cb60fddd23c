// armeye eval segment-suite's parameters (--oneclick-params, --ch4-set): checked before the suite
// is read.
#include <string>

#include <gtest/gtest.h>

#include "cli_runner.hpp"

namespace armeye {
namespace {

using testing::RunCli;

TEST(EvalSegmentSuiteCli, ChecksTheTuningOverridesBeforeAnyOutput) {
  // The overrides are checked before the suite folder is read.
  const auto run = [](const char* set) {
    std::string args = "eval segment-suite /nonexistent-suite --methods ch4 --ch4-set ";
    args += set;
    return RunCli(args);
  };
  auto r = run("nu=-1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("T and nu must be positive"), std::string::npos) << r.err;
  r = run("knu=1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown key 'knu'"), std::string::npos) << r.err;
  r = run("nu=abc");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not a number"), std::string::npos) << r.err;
  r = run("ellipsoid_k_max=6");  // a nested key: valid, so the missing suite is what fails
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/nonexistent-suite"), std::string::npos) << r.err;
}

TEST(EvalSegmentSuiteCli, ReadsTheOneClickParameterFileBeforeAnyOutput) {
  auto r = RunCli(
      "eval segment-suite /nonexistent-suite --methods ch4 --oneclick-params "
      "/nonexistent/oneclick.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("/nonexistent/oneclick.yaml: cannot read parameters"), std::string::npos)
      << r.err;
  r = RunCli("eval segment-suite /nonexistent-suite --methods ch4 --oneclick-params " +
             std::string(ARMEYE_SOURCE_DIR) + "/configs/oneclick_params.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/nonexistent-suite"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace armeye
