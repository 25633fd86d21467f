// libFuzzer: binpick's readers of files a user hands it. BINPICK_FUZZ_READER (set by
// scripts/fuzz.sh) names the reader: mesh-stl, mesh-ply, cloud-pcd, cloud-ply, feature-csv,
// model, grasps-json, cell-json, import-meta, mcap. Every input must end in a value, an error value
// or std::invalid_argument / std::runtime_error: never a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/discriminator.h"
#include "core/gripper_model.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"
#include "storage/import_meta.h"
#include "storage/mcap.h"

namespace {

std::string Reader() {
  const char* r = std::getenv("BINPICK_FUZZ_READER");
  return r ? r : "mesh-stl";
}

// the cloud readers read files (PCL's): the input goes through one in memory-backed /dev/shm
std::string TempFile(const char* ext) {
  return "/dev/shm/binpick_fuzz_" + std::to_string(::getpid()) + ext;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string reader = Reader();
  const std::span<const uint8_t> bytes(data, size);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    if (reader == "mesh-stl") {
      (void)binpick::storage::ParseMesh("stl", bytes);
    } else if (reader == "mesh-ply") {
      (void)binpick::storage::ParseMesh("ply", bytes);
    } else if (reader == "cloud-pcd" || reader == "cloud-ply") {
      const std::string path = TempFile(reader == "cloud-pcd" ? ".pcd" : ".ply");
      std::ofstream(path, std::ios::binary).write(text.data(), static_cast<std::streamsize>(size));
      (void)binpick::storage::ReadCloud(path);
      std::remove(path.c_str());
    } else if (reader == "feature-csv") {
      (void)binpick::storage::ParseFeatureCsv(text);
    } else if (reader == "model") {
      (void)binpick::core::DeserializeModel(bytes);
    } else if (reader == "grasps-json") {
      (void)binpick::storage::ParseGraspsJson(text, binpick::core::GripperModel{});
    } else if (reader == "import-meta") {
      (void)binpick::storage::ParseImportMeta(text, "meta.json", binpick::core::GripperModel{});
    } else if (reader == "mcap") {
      (void)binpick::storage::ReadMcap(bytes);
    } else if (reader == "cell-json") {
      (void)binpick::storage::ParseCellInfoJson(text);
    } else {
      __builtin_trap();  // a reader the script does not know
    }
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
