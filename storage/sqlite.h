#pragma once
/// @file
/// RAII wrappers for sqlite3 handles and prepared statements. Internal to binpick_storage:
/// only its .cc files include this header, so no sqlite3 type reaches a public header.

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace binpick::storage::internal {

/// A SQLite call failed in a way the caller did not expect (I/O error, disk full, corruption).
class SqliteError : public std::runtime_error {
 public:
  SqliteError(const std::string& what, int code) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using DbHandle = std::unique_ptr<sqlite3, DbCloser>;

/// A prepared statement; bind by 1-based index, step, read columns by 0-based index.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  Statement(Statement&&) = default;
  Statement& operator=(Statement&&) = default;

  Statement& Bind(int i, int64_t v);
  Statement& Bind(int i, int v) { return Bind(i, static_cast<int64_t>(v)); }
  Statement& Bind(int i, double v);
  Statement& Bind(int i, std::string_view v);
  Statement& Bind(int i, std::span<const uint8_t> blob);
  Statement& BindNull(int i);
  template <typename T>
  Statement& Bind(int i, const std::optional<T>& v) {
    return v ? Bind(i, *v) : BindNull(i);
  }

  /// Steps once: true while a row is available, false when done. @throws SqliteError.
  bool Step();
  /// Steps to completion, expecting no rows, and resets for the next use.
  void Run();
  /// Resets and clears the bindings.
  void Reset();

  bool IsNull(int col) const;
  int64_t Int(int col) const;
  double Double(int col) const;
  std::string Text(int col) const;
  /// The text without a copy: valid until the next Step or Reset.
  std::string_view TextView(int col) const;
  std::vector<uint8_t> Blob(int col) const;
  std::optional<int64_t> OptInt(int col) const;
  std::optional<double> OptDouble(int col) const;

 private:
  struct Finalizer {
    void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
  };
  sqlite3* db_;
  std::unique_ptr<sqlite3_stmt, Finalizer> stmt_;
};

/// One use of a cached statement: forwards to it and resets it when the use ends, so a
/// half-read SELECT never keeps a read transaction (and an old WAL snapshot) open.
class Lease {
 public:
  explicit Lease(Statement& s) : s_(&s) {}
  Lease(const Lease&) = delete;
  Lease& operator=(const Lease&) = delete;
  ~Lease() { s_->Reset(); }
  operator Statement&() { return *s_; }
  operator const Statement&() const { return *s_; }

  template <typename T>
  Statement& Bind(int i, const T& v) {
    return s_->Bind(i, v);
  }
  Statement& Bind(int i, const char* v) { return s_->Bind(i, std::string_view(v)); }
  Statement& BindNull(int i) { return s_->BindNull(i); }
  bool Step() { return s_->Step(); }
  void Run() { s_->Run(); }
  void Reset() { s_->Reset(); }
  bool IsNull(int c) const { return s_->IsNull(c); }
  int64_t Int(int c) const { return s_->Int(c); }
  double Double(int c) const { return s_->Double(c); }
  std::string Text(int c) const { return s_->Text(c); }
  std::string_view TextView(int c) const { return s_->TextView(c); }
  std::vector<uint8_t> Blob(int c) const { return s_->Blob(c); }
  std::optional<int64_t> OptInt(int c) const { return s_->OptInt(c); }
  std::optional<double> OptDouble(int c) const { return s_->OptDouble(c); }

 private:
  Statement* s_;
};

/// Runs `sql` (one or more statements, no parameters). @throws SqliteError.
void Exec(sqlite3* db, const char* sql);

/// BEGIN IMMEDIATE … COMMIT, rolled back if destroyed before Commit().
class Transaction {
 public:
  explicit Transaction(sqlite3* db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  sqlite3* db_;
  bool done_ = false;
};

}  // namespace binpick::storage::internal
