#include "core/enum_names.h"

#include <gtest/gtest.h>

#include "core/discriminator.h"
#include "core/robot_cell.h"

namespace binpick::core {
namespace {

enum class Colour { kRed, kGreen, kBlue };
constexpr EnumNames<Colour, 3> kColours{
    {{{Colour::kRed, "red"}, {Colour::kGreen, "green"}, {Colour::kBlue, "blue"}}}};

TEST(EnumNamesTest, OneTableServesBothDirectionsAndTheMessages) {
  for (const Colour c : kColours.Values()) EXPECT_EQ(kColours.Parse(kColours.Name(c)), c);
  EXPECT_FALSE(kColours.Parse("Red"));
  EXPECT_FALSE(kColours.Parse(""));
  EXPECT_EQ(kColours.Alternatives(), "red, green or blue");
  EXPECT_EQ(kColours.Names(), (std::vector<std::string>{"red", "green", "blue"}));
}

TEST(EnumNamesTest, TheCoreTablesNameEveryValue) {
  EXPECT_EQ(ModelKindName(ModelKind::kBoostedTrees), "gbt");
  EXPECT_EQ(ParseModelKind("rf"), ModelKind::kRandomForest);
  EXPECT_EQ(PickResultList(), "success, missed, dropped, still-in-box, wrong-part or blocked");
  EXPECT_EQ(AllPickResults().front(), PickResult::kSuccess);
  EXPECT_EQ(ParsePickPhase("lift"), PickPhase::kLift);
}

}  // namespace
}  // namespace binpick::core
