// The pose estimator's view databases kept between processes (app/view_cache.h): written once,
// read back by the next caller, built again when corrupt, never more than eight files, and none
// when the cache is turned off.
#include "app/workflows/view_cache.h"

#include <stdlib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/file_io.h"
#include "core/part_model.h"
#include "tests/test_dir.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

// BINPICK_CACHE_DIR set for the test's length, then as it was
class CacheDir {
 public:
  explicit CacheDir(const std::optional<std::string>& value) {
    if (const char* v = std::getenv("BINPICK_CACHE_DIR")) old_ = v;
    if (value) {
      ::setenv("BINPICK_CACHE_DIR", value->c_str(), 1);
    } else {
      ::unsetenv("BINPICK_CACHE_DIR");
    }
  }
  ~CacheDir() {
    if (old_) {
      ::setenv("BINPICK_CACHE_DIR", old_->c_str(), 1);
    } else {
      ::unsetenv("BINPICK_CACHE_DIR");
    }
  }

 private:
  std::optional<std::string> old_;
};

std::vector<fs::path> ViewFiles(const fs::path& dir) {
  std::vector<fs::path> files;
  if (!fs::exists(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("views-", 0) == 0) files.push_back(e.path());
  }
  return files;
}

// a box of 40 × 30 × 20 mm, seen from 12 views: built in a few tens of milliseconds
core::PoseEstimationConfig Small() {
  core::PoseEstimationConfig c;
  c.sphere_subdivisions = 0;
  c.model_points = 1000;
  return c;
}
const core::TriangleMesh& Box() {
  static const core::TriangleMesh box = core::MakeBoxMesh({0.04, 0.03, 0.02});
  return box;
}

TEST(ViewCacheTest, TheFirstCallWritesTheDatabaseAndTheNextReadsIt) {
  testing::TestDir dir("binpick_view_cache_");
  const CacheDir env((dir.path() / "cache").string());
  ASSERT_EQ(ViewCacheFolder(), dir.path() / "cache");
  const auto built = CachedPoseEstimator(Box(), Small());
  const std::vector<fs::path> files = ViewFiles(dir.path() / "cache");
  ASSERT_EQ(files.size(), 1u);
  const auto saved = core::ReadBinaryFile(files[0]);
  ASSERT_TRUE(saved);
  EXPECT_EQ(saved.value(), built->SaveViews());
  const auto written = fs::last_write_time(files[0]);

  const auto read = CachedPoseEstimator(Box(), Small());  // read, not written again
  EXPECT_EQ(read->SaveViews(), saved.value());
  EXPECT_EQ(fs::last_write_time(files[0]), written);
  EXPECT_EQ(ViewFiles(dir.path() / "cache").size(), 1u);

  // other settings of estimation share the database; others of the database have their own
  core::PoseEstimationConfig by_frame = Small();
  by_frame.frame_ranking = true;
  EXPECT_TRUE(CachedPoseEstimator(Box(), by_frame)->config().frame_ranking);
  EXPECT_EQ(ViewFiles(dir.path() / "cache").size(), 1u);
  core::PoseEstimationConfig coarser = Small();
  coarser.voxel = 0.003;
  EXPECT_NE(CachedPoseEstimator(Box(), coarser)->SaveViews(), saved.value());
  EXPECT_EQ(ViewFiles(dir.path() / "cache").size(), 2u);

  // a bad config is the caller's error, as without the cache
  core::PoseEstimationConfig bad = Small();
  bad.voxel = -1;
  EXPECT_THROW(CachedPoseEstimator(Box(), bad), std::invalid_argument);
}

TEST(ViewCacheTest, ACorruptFileIsBuiltAgainAndWrittenOver) {
  testing::TestDir dir("binpick_view_cache_");
  const CacheDir env(dir.path().string());
  const std::vector<uint8_t> good = CachedPoseEstimator(Box(), Small())->SaveViews();
  const fs::path file = ViewFiles(dir.path()).at(0);
  for (const size_t keep : {good.size() / 2, size_t{3}}) {
    std::vector<uint8_t> bad(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(keep));
    if (keep > 100) bad[keep / 2] ^= 0xff;
    ASSERT_TRUE(core::WriteFileAtomic(file, bad));
    EXPECT_EQ(CachedPoseEstimator(Box(), Small())->SaveViews(), good) << keep;
    EXPECT_EQ(core::ReadBinaryFile(file).value(), good) << keep;
  }
}

TEST(ViewCacheTest, TheFolderKeepsTheEightFilesWrittenLast) {
  testing::TestDir dir("binpick_view_cache_");
  const CacheDir env(dir.path().string());
  const auto long_ago = fs::file_time_type::clock::now() - std::chrono::hours(24);
  for (int k = 0; k < 10; ++k) {
    const fs::path old = dir.path() / ("views-old-" + std::to_string(k) + ".bin");
    std::ofstream(old) << "stale";
    fs::last_write_time(old, long_ago + std::chrono::minutes(k));
  }
  std::ofstream(dir.path() / "notes.txt") << "not the cache's";
  CachedPoseEstimator(Box(), Small());
  const std::vector<fs::path> kept = ViewFiles(dir.path());
  EXPECT_EQ(kept.size(), 8u);
  for (int k = 0; k < 3; ++k) {  // the oldest three went
    EXPECT_FALSE(fs::exists(dir.path() / ("views-old-" + std::to_string(k) + ".bin"))) << k;
  }
  EXPECT_TRUE(fs::exists(dir.path() / "views-old-9.bin"));
  EXPECT_TRUE(fs::exists(dir.path() / "notes.txt"));
}

TEST(ViewCacheTest, AnEmptyVariableKeepsNoneAndAnUnwritableFolderIsLeftAlone) {
  testing::TestDir dir("binpick_view_cache_");
  {
    const CacheDir env{std::string()};
    EXPECT_EQ(ViewCacheFolder(), std::nullopt);
    EXPECT_GT(CachedPoseEstimator(Box(), Small())->num_views(), 0);
  }
  {
    const CacheDir env(std::nullopt);  // then the XDG folder, else the home folder's
    const std::optional<fs::path> folder = ViewCacheFolder();
    ASSERT_TRUE(folder);
    EXPECT_EQ(folder->filename(), "binpick");
  }
  const fs::path file = dir.path() / "a-file";
  std::ofstream(file) << "x";
  const CacheDir env((file / "cache").string());  // a folder inside a file cannot be made
  EXPECT_GT(CachedPoseEstimator(Box(), Small())->num_views(), 0);
  EXPECT_TRUE(ViewFiles(dir.path()).empty());
}

}  // namespace
}  // namespace binpick::app
