#include "core/numbers.h"

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

TEST(NumbersTest, TheWholeTextMustBeTheNumber) {
  EXPECT_EQ(ParseNumber("12.5"), 12.5);
  EXPECT_EQ(ParseNumber("-3e-2"), -0.03);
  EXPECT_EQ(ParseNumber("+4"), 4.0);
  EXPECT_EQ(ParseNumber("0"), 0.0);
  for (const char* bad : {"", " 3", "3 ", "12abc", "abc", "1e999", "nan", "inf", "+-1", "1,5"})
    EXPECT_FALSE(ParseNumber(bad)) << bad;
}

TEST(NumbersTest, WholeNumbersAreDecimalDigitsWithinInt64) {
  EXPECT_EQ(ParseWholeNumber("42"), 42);
  EXPECT_EQ(ParseWholeNumber("-7"), -7);
  EXPECT_EQ(ParseWholeNumber("+9"), 9);
  EXPECT_EQ(ParseWholeNumber("9223372036854775807"), INT64_MAX);
  for (const char* bad : {"", "1.5", "1e3", "9223372036854775808", "0x10", " 1", "+-1", "7a"})
    EXPECT_FALSE(ParseWholeNumber(bad)) << bad;
}

}  // namespace
}  // namespace binpick::core
