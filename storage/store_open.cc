// Store::Open: a SQLite file or a PostgreSQL database, checked, created or migrated.
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

#include "core/version.h"
#include "storage/database.h"
#include "storage/postgres_schema.h"
#include "storage/schema.h"
#include "storage/store.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using core::Result;
using internal::Connection;
using internal::DbError;
using internal::Exec;
using internal::NowUtc;
using internal::Statement;
using internal::Transaction;

static_assert(kSchemaVersion == internal::kPostgresFirstVersion +
                                    static_cast<int>(std::size(internal::kPostgresMigrations)),
              "a new schema version needs its PostgreSQL step beside storage/schema.h's");
static_assert(kSchemaVersion == static_cast<int>(std::size(internal::kMigrations)),
              "storage/schema.h has a step for each schema version");

namespace {

// what store_info holds in a new store
std::vector<std::pair<std::string, std::string>> InitialInfo() {
  const core::FeatureConfig defaults;
  return {{"created_at", NowUtc()},
          {"created_by", core::VersionString()},
          {"bins_y", std::to_string(defaults.bins_y)},
          {"bins_z", std::to_string(defaults.bins_z)},
          {"bin_width_y", std::to_string(defaults.bin_width_y)},
          {"bin_width_z", std::to_string(defaults.bin_width_z)}};
}

void WriteInfo(Connection* db, const std::vector<std::pair<std::string, std::string>>& info) {
  Statement s(db, "INSERT INTO store_info (key, value) VALUES (?, ?)");
  for (const auto& [k, v] : info) {
    s.Bind(1, k).Bind(2, v);
    s.Run();
  }
}

// the file's checks, then SQLite's: an error message, or nothing with `out` open
std::optional<std::string> OpenSqliteStore(const std::filesystem::path& path, Store::Mode mode,
                                           std::unique_ptr<Connection>& out) {
  const std::string name = path.string();
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (!exists && mode == Store::Mode::kOpenExisting)
    return "no such store: " + name + " (create one with 'binpick init')";
  if (exists && !std::filesystem::is_regular_file(path, ec)) return name + " is not a file";
  if (exists && std::filesystem::file_size(path, ec) > 0) {
    // refuse anything that is not SQLite before SQLite touches it
    char header[16] = {};
    std::ifstream in(path, std::ios::binary);
    in.read(header, sizeof(header));
    if (in.gcount() < 16 || std::memcmp(header, "SQLite format 3", 16) != 0) {
      return name + " is not a binpick store (not a SQLite database)";
    }
  }
  auto opened = internal::OpenSqlite(name, mode == Store::Mode::kCreate);
  if (!opened) return "cannot open store " + name + ": " + opened.error();
  std::unique_ptr<Connection> db = std::move(opened).value();
  Connection* c = db.get();
  Exec(c, "PRAGMA foreign_keys = ON");
  int version = 0;
  int app_id = 0;
  int objects = 0;
  {
    Statement v(c, "PRAGMA user_version");
    v.Step();
    version = static_cast<int>(v.Int(0));
    Statement a(c, "PRAGMA application_id");
    a.Step();
    app_id = static_cast<int>(a.Int(0));
    Statement o(c, "SELECT count(*) FROM sqlite_schema");
    o.Step();
    objects = static_cast<int>(o.Int(0));
  }
  if (version > kSchemaVersion) {
    return name + " has store schema version " + std::to_string(version) +
           ", newer than this binpick reads (" + std::to_string(kSchemaVersion) +
           "): use a newer binpick; the file was not changed";
  }
  if ((version > 0 || objects > 0) && app_id != internal::kApplicationId) {
    return name + " is a SQLite database but not a binpick store";
  }
  if (version == 0 && mode == Store::Mode::kOpenExisting)
    return name + " is empty: create a store with 'binpick init'";
  Exec(c, "PRAGMA journal_mode = WAL");
  Exec(c, "PRAGMA synchronous = NORMAL");
  // reads through a memory map and a 64 MB page cache: listing 100,000 trials stays fast
  Exec(c, "PRAGMA mmap_size = 268435456");
  Exec(c, "PRAGMA cache_size = -65536");
  // forward migrations, each in its own transaction; foreign keys off meanwhile, so a
  // migration that rebuilds a parent table (DROP, then RENAME of the new one) cascades
  // nothing, and checked once they have run
  if (version < kSchemaVersion) Exec(c, "PRAGMA foreign_keys = OFF");
  for (int v = version; v < kSchemaVersion; ++v) {
    Transaction tx(c);
    // another process may have migrated the file since this one read its version (a collector
    // creating the store while a reader opens it): under the write lock, the step runs only if
    // the file is still at v
    int now = 0;
    {
      Statement at(c, "PRAGMA user_version");
      at.Step();
      now = static_cast<int>(at.Int(0));
    }
    if (now > v) {
      tx.Commit();
      v = now - 1;
      continue;
    }
    Exec(c, internal::kMigrations[v]);
    if (v == 0) {
      WriteInfo(c, InitialInfo());
      Exec(c, "PRAGMA application_id = " + std::to_string(internal::kApplicationId));
    }
    Exec(c, "PRAGMA user_version = " + std::to_string(v + 1));
    tx.Commit();
  }
  if (version < kSchemaVersion) {
    Statement check(c, "PRAGMA foreign_key_check");
    if (check.Step()) {
      return name + ": a migration left a row of " + check.Text(0) + " without its parent in " +
             check.Text(2);
    }
    Exec(c, "PRAGMA foreign_keys = ON");
  }
  out = std::move(db);
  return std::nullopt;
}

// the store's kind and version from store_info; nullopt for a database without binpick's table
struct PostgresState {
  bool has_info = false;
  int tables = 0;
  std::string application;
  int version = 0;
};
PostgresState ReadPostgresState(Connection* c) {
  PostgresState st;
  Statement t(c,
              "SELECT to_regclass('store_info') IS NOT NULL, (SELECT count(*) FROM pg_tables "
              "WHERE schemaname = current_schema())");
  t.Step();
  st.has_info = t.Int(0) != 0;
  st.tables = static_cast<int>(t.Int(1));
  if (!st.has_info) return st;
  Statement info(
      c, "SELECT key, value FROM store_info WHERE key IN ('application', 'schema_version')");
  while (info.Step()) {
    if (info.TextView(0) == "application") st.application = info.Text(1);
    if (info.TextView(0) == "schema_version") st.version = std::atoi(info.Text(1).c_str());
  }
  return st;
}

std::optional<std::string> OpenPostgresStore(const std::string& url, Store::Mode mode,
                                             std::unique_ptr<Connection>& out) {
  const std::string name = internal::MaskPassword(url);
  auto opened = internal::OpenPostgres(url);
  if (!opened) return "cannot connect to store " + name + ": " + opened.error();
  std::unique_ptr<Connection> db = std::move(opened).value();
  Connection* c = db.get();
  PostgresState st = ReadPostgresState(c);
  if (!st.has_info && mode == Store::Mode::kCreate && st.tables == 0) {
    // collectors started at once on one new database: the first creates the schema, the others
    // wait on the lock and then find it
    Transaction tx(c);
    Exec(c, "SELECT pg_advisory_xact_lock(" + std::to_string(internal::kApplicationId) + ")");
    if (!ReadPostgresState(c).has_info) {
      Exec(c, internal::kPostgresSchema);
      auto info = InitialInfo();
      info.emplace_back("application", internal::kPostgresApplication);
      info.emplace_back("schema_version", std::to_string(internal::kPostgresFirstVersion));
      WriteInfo(c, info);
    }
    tx.Commit();
    st = ReadPostgresState(c);
  }
  if (!st.has_info && st.tables > 0)
    return name + " is a PostgreSQL database with other tables, not a binpick store";
  if (!st.has_info) return name + " is empty: create a store with 'binpick init'";
  if (st.application != internal::kPostgresApplication)
    return name + " is a PostgreSQL database but not a binpick store";
  if (st.version > kSchemaVersion) {
    return name + " has store schema version " + std::to_string(st.version) +
           ", newer than this binpick reads (" + std::to_string(kSchemaVersion) +
           "): use a newer binpick; the database was not changed";
  }
  if (st.version < internal::kPostgresFirstVersion) {
    return name + " has store schema version " + std::to_string(st.version) +
           ", older than any binpick store on PostgreSQL";
  }
  // forward migrations, each in its own transaction, one migrator at a time
  for (int v = st.version; v < kSchemaVersion; ++v) {
    Transaction tx(c);
    Exec(c, "SELECT pg_advisory_xact_lock(" + std::to_string(internal::kApplicationId) + ")");
    if (ReadPostgresState(c).version == v) {
      Exec(c, internal::kPostgresMigrations[v - internal::kPostgresFirstVersion]);
      Exec(c, "UPDATE store_info SET value = '" + std::to_string(v + 1) +
                  "' WHERE key = 'schema_version'");
    }
    tx.Commit();
  }
  out = std::move(db);
  return std::nullopt;
}

}  // namespace

Result<std::unique_ptr<Store>> Store::Open(const std::filesystem::path& path, Mode mode) {
  using R = Result<std::unique_ptr<Store>>;
  auto impl = std::make_unique<Impl>();
  impl->location = path.string();
  // a store written with every candidate a row reads the same as one with packs: the switch
  // for comparing the two (docs/storage.md#candidates)
  if (const char* rows = std::getenv("BINPICK_STORE_CANDIDATE_ROWS"))
    impl->pack_candidates = std::string_view(rows) != "1";
  const bool postgres = internal::IsPostgresUrl(impl->location);
  impl->path = postgres ? std::filesystem::path(internal::MaskPassword(impl->location)) : path;
  try {
    const std::optional<std::string> failed =
        postgres ? OpenPostgresStore(impl->location, mode, impl->db)
                 : OpenSqliteStore(path, mode, impl->db);
    if (failed) return R::Error(*failed);
    Statement info(impl->raw(), "SELECT key, value FROM store_info");
    while (info.Step()) {
      const std::string k = info.Text(0);
      const std::string val = info.Text(1);
      if (k == "bins_y") impl->layout.bins_y = std::stoi(val);
      if (k == "bins_z") impl->layout.bins_z = std::stoi(val);
      if (k == "bin_width_y") impl->layout.bin_width_y = std::stod(val);
      if (k == "bin_width_z") impl->layout.bin_width_z = std::stod(val);
    }
  } catch (const DbError& e) {
    return R::Error("cannot use store " + impl->path.string() + ": " + e.what());
  }
  return R::Ok(std::unique_ptr<Store>(new Store(std::move(impl))));
}

const std::string& Store::location() const { return impl_->location; }

bool IsStoreUrl(std::string_view location) { return internal::IsPostgresUrl(location); }

std::string ShownLocation(std::string_view text) { return internal::MaskPassword(text); }

}  // namespace binpick::storage
