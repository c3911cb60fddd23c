#include "armeye/core/text.hpp"

#include <gtest/gtest.h>

namespace armeye {
namespace {

TEST(OneLine, EscapesControlCharactersAndKeepsEverythingElse) {
  EXPECT_EQ(OneLine("unknown escape character: \n"), "unknown escape character: \\n");
  EXPECT_EQ(OneLine(std::string("a\tb\rc\x1b[31m\x7f", 11)), "a\\tb\\rc\\x1b[31m\\x7f");
  EXPECT_EQ(OneLine(std::string("nul\0end", 7)), "nul\\x00end");
  EXPECT_EQ(OneLine("j\xc3\xa4rvi 0.5 m"), "j\xc3\xa4rvi 0.5 m");  // UTF-8 stays
  EXPECT_EQ(OneLine(""), "");
}

}  // namespace
}  // namespace armeye
