#include "armeye/io/segment_params_io.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace armeye {
namespace {

class ParamsFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = fs::temp_directory_path() /
            ("armeye_params_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".yaml");
  }
  void TearDown() override { fs::remove(path_); }
  std::string Write(const std::string& text) {
    std::ofstream(path_) << text;
    return path_.string();
  }
  fs::path path_;
};

std::string Thrown(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST_F(ParamsFileTest, OneClickFileSetsItsKeysAndKeepsTheOtherDefaults) {
  const OneClickOptions o =
      ReadOneClickOptionsFile(Write("T: 0.02\nnu: 0.5\nellipsoid_k_max: 10\ndml_mu: 50\n"));
  EXPECT_DOUBLE_EQ(o.T, 0.02);
  EXPECT_DOUBLE_EQ(o.nu, 0.5);
  EXPECT_DOUBLE_EQ(o.ellipsoid.k_max, 10);
  EXPECT_DOUBLE_EQ(o.dml.mu, 50);
  EXPECT_EQ(o.max_iterations, OneClickOptions{}.max_iterations);
}

TEST_F(ParamsFileTest, OneClickFileNamesTheFileAndTheKeyThatIsWrong) {
  EXPECT_THAT(Thrown([&] { ReadOneClickOptionsFile(Write("no_such_key: 1\n")); }),
              HasSubstr("unknown key 'no_such_key'"));
  EXPECT_THAT(Thrown([&] { ReadOneClickOptionsFile(Write("max_iterations: 2.5\n")); }),
              HasSubstr("max_iterations: expected an integer"));
  EXPECT_THAT(Thrown([&] { ReadOneClickOptionsFile(Write("T: fast\n")); }),
              HasSubstr("T: not a number"));
  const std::string range = Thrown([&] { ReadOneClickOptionsFile(Write("nu: -1\n")); });
  EXPECT_THAT(range, HasSubstr(path_.string()));
  EXPECT_THAT(range, HasSubstr("T and nu must be positive"));
  EXPECT_THAT(Thrown([&] { ReadOneClickOptionsFile(Write("- 1\n- 2\n")); }),
              HasSubstr("expected a map"));
  EXPECT_THAT(Thrown([] { ReadOneClickOptionsFile("/nonexistent/oneclick.yaml"); }),
              HasSubstr("/nonexistent/oneclick.yaml: cannot read parameters"));
}

TEST_F(ParamsFileTest, EveryOneClickKeyRoundTripsThroughAFile) {
  std::string text;
  for (const auto& [key, value] : OneClickOptionsToKeyValues(OneClickOptions{}))
    text += key + ": " + std::to_string(value) + "\n";
  const OneClickOptions o = ReadOneClickOptionsFile(Write(text));
  EXPECT_EQ(OneClickOptionsToKeyValues(o), OneClickOptionsToKeyValues(OneClickOptions{}));
}

// A shipped parameters file read back (`got`) equals the defaults (`want`) key for key, and the
// file spells out every key on a line of its own.
void ExpectHoldsEveryKeyAtItsDefault(const std::string& path,
                                     const std::vector<std::pair<std::string, double>>& got,
                                     const std::vector<std::pair<std::string, double>>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].first, want[i].first);
    EXPECT_NEAR(got[i].second, want[i].second, 1e-12 * (1 + std::abs(want[i].second)))
        << want[i].first;
  }
  std::ifstream in(path);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const auto& [key, value] : want) EXPECT_THAT(all, HasSubstr("\n" + key + ": ")) << key;
}

// The shipped example must stay the defaults, key for key (so it documents them truly).
TEST(ShippedParams, OneClickExampleHoldsEveryKeyAtItsDefault) {
  const std::string path = std::string(ARMEYE_SOURCE_DIR) + "/configs/oneclick_params.yaml";
  ExpectHoldsEveryKeyAtItsDefault(path, OneClickOptionsToKeyValues(ReadOneClickOptionsFile(path)),
                                  OneClickOptionsToKeyValues(OneClickOptions{}));
}

// The chapter-3 example too: every key, at its default (a new parameter lands in both).
TEST(ShippedParams, SegmentExampleHoldsEveryKeyAtItsDefault) {
  const std::string path = std::string(ARMEYE_SOURCE_DIR) + "/configs/segment_params.yaml";
  ExpectHoldsEveryKeyAtItsDefault(path, SegmentParamsToKeyValues(ReadSegmentParamsFile(path)),
                                  SegmentParamsToKeyValues(SegmentParams{}));
}

TEST(ShippedParams, SegmentExampleIsReadable) {
  EXPECT_NO_THROW(
      ReadSegmentParamsFile(std::string(ARMEYE_SOURCE_DIR) + "/configs/segment_params.yaml"));
}

}  // namespace
}  // namespace armeye
