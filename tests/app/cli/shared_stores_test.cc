// The stores many tests read (tests/app/cli/shared_fixture.h), made first: this file is linked
// first, so ctest, which runs tests by number on a clean build, starts these three side by side on
// two cores, instead of letting the second reader of a store wait for the first to make it.
#include <filesystem>

#include <gtest/gtest.h>

#include "tests/app/cli/shared_fixture.h"

namespace {

namespace fs = std::filesystem;

TEST(SharedStores, TheDemoIsMade) {
  const fs::path dir = binpick::testing::DemoFixture();
  ASSERT_FALSE(dir.empty());
  EXPECT_TRUE(fs::exists(dir / "demo" / "store.db"));
  EXPECT_TRUE(fs::exists(dir / "demo" / "held-out.db"));
}

TEST(SharedStores, TheFailureStoreIsMade) {
  const fs::path dir = binpick::testing::FailureStoreFixture();
  ASSERT_FALSE(dir.empty());
  EXPECT_GT(fs::file_size(dir / "s.db"), 0u);
}

TEST(SharedStores, TheExperimentStoreIsMade) {
  const fs::path dir = binpick::testing::ExperimentFixture();
  ASSERT_FALSE(dir.empty());
  EXPECT_GT(fs::file_size(dir / "e.db"), 0u);
  EXPECT_FALSE(binpick::testing::FixtureOutput(dir).empty());
}

}  // namespace
