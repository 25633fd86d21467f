// The SQLite back end of the store's connection (storage/database.h).
#include <sqlite3.h>

#include "storage/database.h"

namespace binpick::storage::internal {

namespace {

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using DbHandle = std::unique_ptr<sqlite3, DbCloser>;

[[noreturn]] void Fail(sqlite3* db, int code, std::string_view what) {
  const int primary = (db ? sqlite3_extended_errcode(db) : code) & 0xff;
  throw DbError(std::string(what) + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(code)),
                primary == SQLITE_CONSTRAINT);
}

class SqliteStatement final : public StatementBackend {
 public:
  SqliteStatement(sqlite3* db, std::string_view sql) : db_(db) {
    sqlite3_stmt* s = nullptr;
    const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()),
                                      SQLITE_PREPARE_PERSISTENT, &s, nullptr);
    if (rc != SQLITE_OK) Fail(db, rc, "cannot prepare '" + std::string(sql.substr(0, 60)) + "'");
    stmt_.reset(s);
  }

  void Bind(int i, int64_t v) override { Check(sqlite3_bind_int64(stmt_.get(), i, v)); }
  void Bind(int i, double v) override { Check(sqlite3_bind_double(stmt_.get(), i, v)); }
  void Bind(int i, std::string_view v) override {
    Check(sqlite3_bind_text64(stmt_.get(), i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  void Bind(int i, std::span<const uint8_t> blob) override {
    // an empty blob is bound as a zero-length blob, not NULL
    static const uint8_t kEmpty = 0;
    const void* data = blob.empty() ? &kEmpty : blob.data();
    Check(sqlite3_bind_blob64(stmt_.get(), i, data, blob.size(), SQLITE_TRANSIENT));
  }
  void BindNull(int i) override { Check(sqlite3_bind_null(stmt_.get(), i)); }

  bool Step() override {
    const int rc = sqlite3_step(stmt_.get());
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    const std::string sql = sqlite3_sql(stmt_.get());
    sqlite3_reset(stmt_.get());
    Fail(db_, rc, "cannot run '" + sql.substr(0, 60) + "'");
  }
  void Reset() override {
    sqlite3_reset(stmt_.get());
    sqlite3_clear_bindings(stmt_.get());
  }

  int ColumnCount() const override { return sqlite3_column_count(stmt_.get()); }
  std::string ColumnName(int col) const override {
    const char* n = sqlite3_column_name(stmt_.get(), col);
    return n ? n : "";
  }
  ValueType Type(int col) const override {
    switch (sqlite3_column_type(stmt_.get(), col)) {
      case SQLITE_INTEGER:
        return ValueType::kInteger;
      case SQLITE_FLOAT:
        return ValueType::kReal;
      case SQLITE_TEXT:
        return ValueType::kText;
      case SQLITE_BLOB:
        return ValueType::kBlob;
      default:
        return ValueType::kNull;
    }
  }
  int64_t Int(int col) const override { return sqlite3_column_int64(stmt_.get(), col); }
  double Double(int col) const override { return sqlite3_column_double(stmt_.get(), col); }
  std::string_view TextView(int col) const override {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_.get(), col));
    return p ? std::string_view(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_.get(), col)))
             : std::string_view();
  }
  std::vector<uint8_t> Blob(int col) const override {
    const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_.get(), col));
    const int n = sqlite3_column_bytes(stmt_.get(), col);
    return p ? std::vector<uint8_t>(p, p + n) : std::vector<uint8_t>();
  }

 private:
  void Check(int rc) const {
    if (rc != SQLITE_OK) Fail(db_, rc, "bind");
  }
  struct Finalizer {
    void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
  };
  sqlite3* db_;
  std::unique_ptr<sqlite3_stmt, Finalizer> stmt_;
};

class SqliteConnection final : public Connection {
 public:
  explicit SqliteConnection(DbHandle db) : db_(std::move(db)) {}
  Dialect dialect() const override { return Dialect::kSqlite; }
  std::unique_ptr<StatementBackend> Prepare(std::string_view sql) override {
    return std::make_unique<SqliteStatement>(db_.get(), sql);
  }
  void Exec(const std::string& sql) override {
    char* err = nullptr;
    const int rc = sqlite3_exec(db_.get(), sql.c_str(), nullptr, nullptr, &err);
    if (rc != SQLITE_OK) {
      const std::string msg = err ? err : sqlite3_errstr(rc);
      sqlite3_free(err);
      throw DbError(msg, (rc & 0xff) == SQLITE_CONSTRAINT);
    }
  }
  int64_t LastInsertId() override { return sqlite3_last_insert_rowid(db_.get()); }
  void Begin() override { Exec("BEGIN IMMEDIATE"); }
  void RollbackQuietly() noexcept override {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
  }

 private:
  DbHandle db_;
};

}  // namespace

core::Result<std::unique_ptr<Connection>> OpenSqlite(const std::string& file, bool create) {
  using R = core::Result<std::unique_ptr<Connection>>;
  sqlite3* raw = nullptr;
  // a Store is used from one thread at a time: no per-call mutex (SQLite's multi-thread mode)
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX | (create ? SQLITE_OPEN_CREATE : 0);
  const int rc = sqlite3_open_v2(file.c_str(), &raw, flags, nullptr);
  DbHandle db(raw);
  if (rc != SQLITE_OK) return R::Error(raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc));
  sqlite3_busy_timeout(db.get(), 5000);
  sqlite3_extended_result_codes(db.get(), 1);
  return R::Ok(std::make_unique<SqliteConnection>(std::move(db)));
}

}  // namespace binpick::storage::internal
