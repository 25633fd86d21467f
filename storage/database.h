#pragma once
/// @file
/// The store's database connection, with two back ends: SQLite (a file, the embedded default)
/// and PostgreSQL (a server shared by many machines). Internal to binpick_storage: only its .cc
/// files include this header, so neither sqlite3 nor libpq types reach a public header.
///
/// The store's SQL is written once, in the subset both engines share, with `?` or `?N`
/// parameters; the PostgreSQL back end numbers them `$N` and drops SQLite's `INDEXED BY`
/// hints. Statements bind by 1-based index and read columns by 0-based index.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace binpick::storage::internal {

/// Which engine a connection talks to.
enum class Dialect { kSqlite, kPostgres };

/// A database call failed in a way the caller did not expect (I/O error, disk full, a lost
/// connection, corruption), or broke a constraint (`constraint()`).
class DbError : public std::runtime_error {
 public:
  DbError(const std::string& what, bool constraint, bool connection_lost = false)
      : std::runtime_error(what), constraint_(constraint), connection_lost_(connection_lost) {}
  /// A NOT NULL, CHECK, UNIQUE or FOREIGN KEY constraint refused the statement.
  bool constraint() const { return constraint_; }
  /// The server went away (PostgreSQL only).
  bool connection_lost() const { return connection_lost_; }

 private:
  bool constraint_;
  bool connection_lost_;
};

/// The storage class of one column value, as the engine reports it.
enum class ValueType { kNull, kInteger, kReal, kText, kBlob };

/// One engine's prepared statement (the Statement class below forwards to it).
class StatementBackend {
 public:
  virtual ~StatementBackend() = default;
  virtual void Bind(int i, int64_t v) = 0;
  virtual void Bind(int i, double v) = 0;
  virtual void Bind(int i, std::string_view v) = 0;
  virtual void Bind(int i, std::span<const uint8_t> blob) = 0;
  virtual void BindNull(int i) = 0;
  virtual bool Step() = 0;
  virtual void Reset() = 0;
  virtual int ColumnCount() const = 0;
  virtual std::string ColumnName(int col) const = 0;
  virtual ValueType Type(int col) const = 0;
  virtual int64_t Int(int col) const = 0;
  virtual double Double(int col) const = 0;
  virtual std::string_view TextView(int col) const = 0;
  virtual std::vector<uint8_t> Blob(int col) const = 0;
};

/// An open database: one engine, used from one thread at a time.
class Connection {
 public:
  virtual ~Connection() = default;
  virtual Dialect dialect() const = 0;
  virtual std::unique_ptr<StatementBackend> Prepare(std::string_view sql) = 0;
  /// Runs `sql` (one or more statements, no parameters). @throws DbError.
  virtual void Exec(const std::string& sql) = 0;
  /// The id the last INSERT into a table with an id column gave its row.
  virtual int64_t LastInsertId() = 0;
  /// Starts a write transaction: SQLite's BEGIN IMMEDIATE, PostgreSQL's BEGIN.
  virtual void Begin() = 0;
  /// Rolls back without throwing (a lost connection has nothing to roll back).
  virtual void RollbackQuietly() noexcept = 0;
};

/// Opens a SQLite database file. `create`: create the file when it does not exist. Fails with
/// the engine's message.
core::Result<std::unique_ptr<Connection>> OpenSqlite(const std::string& file, bool create);

/// Connects to PostgreSQL with a libpq connection URI (`postgresql://…`). Fails with libpq's
/// message, passwords masked.
core::Result<std::unique_ptr<Connection>> OpenPostgres(const std::string& url);

/// True for `postgresql://…` and `postgres://…`.
bool IsPostgresUrl(std::string_view location);

/// `text` as it may be shown: in each `postgresql://` URL in it, the password (`user:secret@`,
/// `password=secret`) is replaced by `***`; the rest is unchanged.
std::string MaskPassword(std::string_view text);

/// A prepared statement; bind by 1-based index, step, read columns by 0-based index.
class Statement {
 public:
  Statement(Connection* db, std::string_view sql) : s_(db->Prepare(sql)) {}
  Statement(Statement&&) = default;
  Statement& operator=(Statement&&) = default;

  Statement& Bind(int i, int64_t v) {
    s_->Bind(i, v);
    return *this;
  }
  Statement& Bind(int i, int v) { return Bind(i, static_cast<int64_t>(v)); }
  Statement& Bind(int i, double v) {
    s_->Bind(i, v);
    return *this;
  }
  Statement& Bind(int i, std::string_view v) {
    s_->Bind(i, v);
    return *this;
  }
  Statement& Bind(int i, const std::string& v) { return Bind(i, std::string_view(v)); }
  Statement& Bind(int i, const char* v) { return Bind(i, std::string_view(v)); }
  Statement& Bind(int i, std::span<const uint8_t> blob) {
    s_->Bind(i, blob);
    return *this;
  }
  Statement& Bind(int i, const std::vector<uint8_t>& blob) {
    return Bind(i, std::span<const uint8_t>(blob));
  }
  Statement& BindNull(int i) {
    s_->BindNull(i);
    return *this;
  }
  template <typename T>
  Statement& Bind(int i, const std::optional<T>& v) {
    return v ? Bind(i, *v) : BindNull(i);
  }

  /// Steps once: true while a row is available, false when done. @throws DbError.
  bool Step() { return s_->Step(); }
  /// Steps to completion, expecting no rows, and resets for the next use.
  void Run() {
    while (Step()) {
    }
    Reset();
  }
  /// Resets and clears the bindings.
  void Reset() { s_->Reset(); }

  int ColumnCount() const { return s_->ColumnCount(); }
  std::string ColumnName(int col) const { return s_->ColumnName(col); }
  ValueType Type(int col) const { return s_->Type(col); }
  bool IsNull(int col) const { return s_->Type(col) == ValueType::kNull; }
  int64_t Int(int col) const { return s_->Int(col); }
  double Double(int col) const { return s_->Double(col); }
  std::string Text(int col) const { return std::string(s_->TextView(col)); }
  /// The text without a copy: valid until the next Step or Reset.
  std::string_view TextView(int col) const { return s_->TextView(col); }
  std::vector<uint8_t> Blob(int col) const { return s_->Blob(col); }
  std::optional<int64_t> OptInt(int col) const {
    return IsNull(col) ? std::nullopt : std::optional<int64_t>(Int(col));
  }
  std::optional<double> OptDouble(int col) const {
    return IsNull(col) ? std::nullopt : std::optional<double>(Double(col));
  }

 private:
  std::unique_ptr<StatementBackend> s_;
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

/// Runs `sql` (one or more statements, no parameters). @throws DbError.
inline void Exec(Connection* db, const std::string& sql) { db->Exec(sql); }

/// A write transaction, rolled back if destroyed before Commit().
class Transaction {
 public:
  explicit Transaction(Connection* db) : db_(db) { db_->Begin(); }
  ~Transaction() {
    if (!done_) db_->RollbackQuietly();
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit() {
    db_->Exec("COMMIT");
    done_ = true;
  }

 private:
  Connection* db_;
  bool done_ = false;
};

}  // namespace binpick::storage::internal
