#pragma once
// A fresh PostgreSQL database per test, and one-column queries on either back end for checks, on
// the throw-away cluster that ctest starts (scripts/pg-cluster.sh, the fixture 'postgres' in
// tests/CMakeLists.txt), dropped when the test ends. The cluster's URL comes from
// $BINPICK_TEST_POSTGRES; a test run outside ctest without it fails with a message saying how to
// start one.
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace binpick::testing {

/// The cluster's admin URL (its 'postgres' database), or "" when none is configured.
inline std::string PostgresAdminUrl() {
  const char* url = std::getenv("BINPICK_TEST_POSTGRES");
  return url ? url : "";
}

/// Runs one statement on `url`; the error text, or "" on success.
inline std::string PostgresExec(const std::string& url, const std::string& sql) {
  PGconn* c = PQconnectdb(url.c_str());
  std::string error;
  if (PQstatus(c) != CONNECTION_OK) {
    error = PQerrorMessage(c);
  } else {
    PGresult* r = PQexec(c, sql.c_str());
    if (PQresultStatus(r) != PGRES_COMMAND_OK && PQresultStatus(r) != PGRES_TUPLES_OK)
      error = PQresultErrorMessage(r);
    PQclear(r);
  }
  PQfinish(c);
  return error;
}

/// The first column of every row `sql` gives on `url`, in the order it gives them.
inline std::vector<std::string> PostgresRows(const std::string& url, const std::string& sql) {
  PGconn* c = PQconnectdb(url.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  std::vector<std::string> out;
  if (PQresultStatus(r) == PGRES_TUPLES_OK) {
    for (int i = 0; i < PQntuples(r); ++i) out.emplace_back(PQgetvalue(r, i, 0));
  }
  PQclear(r);
  PQfinish(c);
  return out;
}

/// The first value of the first row of `sql` on `url` ("" when there is none).
inline std::string PostgresValue(const std::string& url, const std::string& sql) {
  const std::vector<std::string> rows = PostgresRows(url, sql);
  return rows.empty() ? "" : rows.front();
}

/// The first column of every row `sql` gives on the SQLite file `file`.
inline std::vector<std::string> SqliteRows(const std::string& file, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open(file.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr);
  std::vector<std::string> out;
  while (sqlite3_step(s) == SQLITE_ROW)
    out.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

/// `url` (of the cluster's 'postgres' database) with another database name.
inline std::string WithDatabase(const std::string& url, const std::string& db) {
  const std::size_t at = url.find("/postgres");
  return url.substr(0, at) + "/" + db + url.substr(at + 9);
}

/// A new, empty database on the test cluster, dropped (with its connections) at the end.
class TestDatabase {
 public:
  TestDatabase() {
    const std::string admin = PostgresAdminUrl();
    if (admin.empty()) {
      ADD_FAILURE() << "BINPICK_TEST_POSTGRES is not set: run the tests through ctest (it starts a "
                       "cluster with scripts/pg-cluster.sh), or set it to a cluster's URL";
      return;
    }
    static std::atomic<int> counter{0};
    name_ = "binpick_test_" + std::to_string(::getpid()) + "_" + std::to_string(++counter);
    const std::string error = PostgresExec(admin, "CREATE DATABASE " + name_);
    if (!error.empty()) ADD_FAILURE() << "cannot create a test database: " << error;
    url_ = WithDatabase(admin, name_);
  }
  ~TestDatabase() {
    if (!name_.empty())
      PostgresExec(PostgresAdminUrl(), "DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  }
  TestDatabase(const TestDatabase&) = delete;
  TestDatabase& operator=(const TestDatabase&) = delete;

  /// The database's URL (as the cluster's superuser).
  const std::string& url() const { return url_; }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  std::string url_;
};

}  // namespace binpick::testing
