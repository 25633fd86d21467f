#include "storage/sqlite.h"

namespace binpick::storage::internal {

namespace {
[[noreturn]] void Fail(sqlite3* db, int code, std::string_view what) {
  throw SqliteError(std::string(what) + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(code)),
                    code);
}
}  // namespace

Statement::Statement(sqlite3* db, std::string_view sql) : db_(db) {
  sqlite3_stmt* s = nullptr;
  const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &s, nullptr);
  if (rc != SQLITE_OK) Fail(db, rc, "cannot prepare '" + std::string(sql.substr(0, 60)) + "'");
  stmt_.reset(s);
}

Statement& Statement::Bind(int i, int64_t v) {
  if (const int rc = sqlite3_bind_int64(stmt_.get(), i, v); rc != SQLITE_OK) Fail(db_, rc, "bind");
  return *this;
}
Statement& Statement::Bind(int i, double v) {
  if (const int rc = sqlite3_bind_double(stmt_.get(), i, v); rc != SQLITE_OK) Fail(db_, rc, "bind");
  return *this;
}
Statement& Statement::Bind(int i, std::string_view v) {
  if (const int rc =
          sqlite3_bind_text64(stmt_.get(), i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
      rc != SQLITE_OK) {
    Fail(db_, rc, "bind");
  }
  return *this;
}
Statement& Statement::Bind(int i, std::span<const uint8_t> blob) {
  // an empty blob is bound as a zero-length blob, not NULL
  static const uint8_t kEmpty = 0;
  const void* data = blob.empty() ? &kEmpty : blob.data();
  if (const int rc = sqlite3_bind_blob64(stmt_.get(), i, data, blob.size(), SQLITE_TRANSIENT);
      rc != SQLITE_OK) {
    Fail(db_, rc, "bind");
  }
  return *this;
}
Statement& Statement::BindNull(int i) {
  if (const int rc = sqlite3_bind_null(stmt_.get(), i); rc != SQLITE_OK) Fail(db_, rc, "bind");
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_.get());
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const std::string sql = sqlite3_sql(stmt_.get());
  sqlite3_reset(stmt_.get());
  Fail(db_, rc, "cannot run '" + sql.substr(0, 60) + "'");
}

void Statement::Run() {
  while (Step()) {
  }
  Reset();
}

void Statement::Reset() {
  sqlite3_reset(stmt_.get());
  sqlite3_clear_bindings(stmt_.get());
}

bool Statement::IsNull(int col) const {
  return sqlite3_column_type(stmt_.get(), col) == SQLITE_NULL;
}
int64_t Statement::Int(int col) const { return sqlite3_column_int64(stmt_.get(), col); }
double Statement::Double(int col) const { return sqlite3_column_double(stmt_.get(), col); }
std::string Statement::Text(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_.get(), col));
  return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_.get(), col)))
           : std::string();
}
std::string_view Statement::TextView(int col) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_.get(), col));
  return p ? std::string_view(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_.get(), col)))
           : std::string_view();
}

std::vector<uint8_t> Statement::Blob(int col) const {
  const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_.get(), col));
  const int n = sqlite3_column_bytes(stmt_.get(), col);
  return p ? std::vector<uint8_t>(p, p + n) : std::vector<uint8_t>();
}
std::optional<int64_t> Statement::OptInt(int col) const {
  return IsNull(col) ? std::nullopt : std::optional<int64_t>(Int(col));
}
std::optional<double> Statement::OptDouble(int col) const {
  return IsNull(col) ? std::nullopt : std::optional<double>(Double(col));
}

void Exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw SqliteError(msg, rc);
  }
}

Transaction::Transaction(sqlite3* db) : db_(db) { Exec(db_, "BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::Commit() {
  Exec(db_, "COMMIT");
  done_ = true;
}

}  // namespace binpick::storage::internal
