// binpick copy SRC DST: a whole store between files and PostgreSQL databases, checked by digest.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "app/cli/commands.h"
#include "app/workflows/stores.h"
#include "storage/store.h"

namespace binpick::app {

namespace {

void RunCopy(const std::string& from, const std::string& to) {
  using storage::ShownLocation;
  if (from == to)
    throw std::invalid_argument("copy needs two different stores, got " + ShownLocation(from) +
                                " twice");
  const auto start = std::chrono::steady_clock::now();
  auto source = OpenStore(from);
  std::error_code ec;
  const bool new_file = !storage::IsStoreUrl(to) && !std::filesystem::exists(to, ec);
  auto target = OpenOrCreateStore(to);
  // a failed copy into a file it made leaves no file behind
  auto drop_new_file = [&] {
    if (!new_file) return;
    target.reset();
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(to + suffix, ec);
  };
  // progress on a terminal only: a log gets the summary
  const bool tty = ::isatty(2) == 1;
  const auto copied = target->CopyFrom(*source, [tty](std::string_view table, int64_t rows) {
    if (tty)
      std::cerr << "\r  " << table << ": " << rows << " rows" << std::string(12, ' ') << std::flush;
  });
  if (tty) std::cerr << "\r" << std::string(60, ' ') << "\r";
  if (!copied) {
    drop_new_file();
    throw std::runtime_error(copied.error());
  }
  const std::string digest_from = source->ContentDigest();
  const std::string digest_to = target->ContentDigest();
  if (digest_from != digest_to) {
    const auto a = source->TableDigests();
    const auto b = target->TableDigests();
    std::string tables;
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
      if (a[i].second != b[i].second) tables += (tables.empty() ? "" : ", ") + a[i].first;
    }
    const std::string message = "the copy in " + target->path().string() + " differs from " +
                                source->path().string() + " in " + tables;
    drop_new_file();
    throw std::runtime_error(message);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "copied " << source->path().string() << " to " << target->path().string() << " in "
            << seconds << " s:";
  for (const auto& [table, rows] : copied.value().rows) {
    if (rows > 0) std::cout << " " << table << " " << rows << ";";
  }
  std::cout << "\n  content digest " << digest_to << " on both\n";
}

}  // namespace

void RegisterCopyCommand(CLI::App& app) {
  auto from = std::make_shared<std::string>();
  auto to = std::make_shared<std::string>();
  CLI::App* copy = app.add_subcommand(
      "copy",
      "Copy a whole store (trials, sensor data, label histories, models, ids) between SQLite files "
      "and PostgreSQL databases, in one transaction, and check the copy by its content digest");
  copy->add_option("source", *from, "Store to copy: a file (SQLite) or a postgresql:// URL")
      ->required();
  copy->add_option(
          "destination", *to,
          "Store to copy into: a new file, or an empty PostgreSQL database (postgresql:// URL)")
      ->required();
  copy->callback([from, to] { RunCopy(*from, *to); });
}

}  // namespace binpick::app
