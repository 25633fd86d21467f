#include "core/file_io.h"

#include <unistd.h>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace binpick::core {

Result<std::vector<uint8_t>> ReadBinaryFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return Result<std::vector<uint8_t>>::Error("cannot open " + path.string() + ": " +
                                               std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) return Result<std::vector<uint8_t>>::Error("cannot read " + path.string());
  return Result<std::vector<uint8_t>>::Ok(std::move(bytes));
}

Result<std::string> ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in)
    return Result<std::string>::Error("cannot open " + path.string() + ": " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Result<std::string>::Error("cannot read " + path.string());
  return Result<std::string>::Ok(ss.str());
}

Result<Unit> WriteFileAtomic(const std::filesystem::path& path, std::span<const uint8_t> bytes) {
  const std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      return Result<Unit>::Error("cannot create " + tmp.string() + ": " + std::strerror(errno));
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      return Result<Unit>::Error("cannot write " + tmp.string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return Result<Unit>::Error("cannot move " + tmp.string() + " to " + path.string() + ": " +
                               ec.message());
  }
  return Result<Unit>::Ok({});
}

Result<Unit> WriteTextFileAtomic(const std::filesystem::path& path, const std::string& text) {
  return WriteFileAtomic(path, {reinterpret_cast<const uint8_t*>(text.data()), text.size()});
}

}  // namespace binpick::core
