// The pose estimator's view database kept on disk between processes (app/view_cache.h).
#include "app/workflows/view_cache.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "core/file_io.h"
#include "storage/store.h"

namespace binpick::app {

namespace {

constexpr int kKeptFiles = 8;

template <typename T>
void Append(std::string& key, const T& value) {
  key.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// The running executable (its size and modification time): a view database is only read by
// the build that wrote it, since another build may render or describe views otherwise.
std::string ExecutableKey() {
  struct stat s {};
  std::string key;
  if (::stat("/proc/self/exe", &s) != 0) return key;
  Append(key, s.st_size);
  Append(key, s.st_mtim.tv_sec);
  Append(key, s.st_mtim.tv_nsec);
  return key;
}

// the first 16 hexadecimal digits of the key's SHA-256
std::string Short(std::string_view key) { return storage::Sha256Hex(key).substr(0, 16); }

// The mesh and the settings the database is made of.
std::string DatabaseKey(const core::TriangleMesh& mesh, const core::PoseEstimationConfig& c) {
  const std::vector<uint8_t> key = core::PoseEstimator::DatabaseKey(mesh, c);
  return {reinterpret_cast<const char*>(key.data()), key.size()};
}

// Keeps the kKeptFiles view databases written last.
void Prune(const std::filesystem::path& folder) {
  std::error_code ec;
  std::vector<std::pair<std::filesystem::file_time_type, std::filesystem::path>> files;
  for (const auto& e : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("views-", 0) != 0 || e.path().extension() != ".bin") continue;
    files.emplace_back(e.last_write_time(ec), e.path());
  }
  if (static_cast<int>(files.size()) <= kKeptFiles) return;
  std::sort(files.begin(), files.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  for (size_t i = kKeptFiles; i < files.size(); ++i) std::filesystem::remove(files[i].second, ec);
}

}  // namespace

std::optional<std::filesystem::path> ViewCacheFolder() {
  if (const char* dir = std::getenv("BINPICK_CACHE_DIR")) {
    if (*dir == '\0') return std::nullopt;
    return std::filesystem::path(dir);
  }
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0') {
    return std::filesystem::path(xdg) / "binpick";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return std::filesystem::path(home) / ".cache" / "binpick";
  }
  return std::nullopt;
}

std::shared_ptr<const core::PoseEstimator> CachedPoseEstimator(
    const core::TriangleMesh& mesh, const core::PoseEstimationConfig& config) {
  config.Validate();  // bad settings are the caller's error, never a cache miss
  const std::optional<std::filesystem::path> folder = ViewCacheFolder();
  const std::string executable = ExecutableKey();  // none: no file name could tell builds apart
  if (!folder || executable.empty()) {
    return std::make_shared<const core::PoseEstimator>(mesh, config);
  }
  const std::filesystem::path file =
      *folder / ("views-" + Short(executable) + "-" + Short(DatabaseKey(mesh, config)) + ".bin");
  if (auto saved = core::ReadBinaryFile(file)) {
    try {
      return std::make_shared<const core::PoseEstimator>(mesh, config, saved.value());
    } catch (const std::invalid_argument&) {
      // corrupt, or (a key's collision) another database: built again and written over
    }
  }
  auto built = std::make_shared<const core::PoseEstimator>(mesh, config);
  std::error_code ec;
  std::filesystem::create_directories(*folder, ec);
  if (!ec && core::WriteFileAtomic(file, built->SaveViews())) Prune(*folder);
  return built;
}

}  // namespace binpick::app
