#pragma once
// A fresh PostgreSQL database per test on the throw-away cluster that ctest starts
// (scripts/pg-cluster.sh, the fixture 'postgres' in tests/CMakeLists.txt), dropped when the test
// ends. The cluster's URL comes from $BINPICK_TEST_POSTGRES; a test run outside ctest without
// it fails with a message saying how to start one.
#include <libpq-fe.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>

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

/// The first value of the first row of `sql` on `url` ("" when there is none).
inline std::string PostgresValue(const std::string& url, const std::string& sql) {
  PGconn* c = PQconnectdb(url.c_str());
  PGresult* r = PQexec(c, sql.c_str());
  std::string v = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) > 0 ? PQgetvalue(r, 0, 0) : "";
  PQclear(r);
  PQfinish(c);
  return v;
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
    if (!name_.empty()) PostgresExec(PostgresAdminUrl(), "DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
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
