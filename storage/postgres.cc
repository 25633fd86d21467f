// The PostgreSQL back end of the store's connection (storage/database.h), on libpq.
//
// Statements are prepared on the server once per connection with their parameter types left to
// the server to infer from the SQL; values travel as text (integers in decimal, doubles in their
// shortest exact decimal form) except blobs, which travel as binary. Results come back as text:
// bytea in PostgreSQL's hex form, decoded here.
#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cstring>

#include "storage/database.h"

namespace binpick::storage::internal {

namespace {

// the OIDs of the built-in types whose values this back end reads (pg_type.h)
constexpr Oid kBoolOid = 16;
constexpr Oid kByteaOid = 17;
constexpr Oid kInt8Oid = 20;
constexpr Oid kInt2Oid = 21;
constexpr Oid kInt4Oid = 23;
constexpr Oid kOidOid = 26;
constexpr Oid kFloat4Oid = 700;
constexpr Oid kFloat8Oid = 701;
constexpr Oid kNumericOid = 1700;

// libpq's messages end with a newline and may hold a second, indented hint line: the first
// line, trimmed
std::string FirstLine(const char* message) {
  std::string m = message ? message : "";
  if (const auto nl = m.find('\n'); nl != std::string::npos) m.resize(nl);
  while (!m.empty() && (m.back() == ' ' || m.back() == '\r')) m.pop_back();
  return m.empty() ? "unknown PostgreSQL error" : m;
}

// `?N` -> `$N`, `?` -> `$k` (counting), outside quoted literals; SQLite's `INDEXED BY name`
// hint dropped
std::string Translate(std::string_view sql) {
  std::string out;
  out.reserve(sql.size() + 16);
  int next = 0;
  bool quoted = false;
  for (std::size_t i = 0; i < sql.size(); ++i) {
    const char c = sql[i];
    if (c == '\'') quoted = !quoted;
    if (quoted || c != '?') {
      if (!quoted && sql.substr(i, 11) == "INDEXED BY ") {
        i += 11;
        while (i < sql.size() && sql[i] != ' ') ++i;
        continue;
      }
      out += c;
      continue;
    }
    std::size_t j = i + 1;
    while (j < sql.size() && sql[j] >= '0' && sql[j] <= '9') ++j;
    if (j > i + 1) {
      out += '$';
      out.append(sql.substr(i + 1, j - i - 1));
      i = j - 1;
    } else {
      out += '$' + std::to_string(++next);
    }
  }
  return out;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

struct ResultCloser {
  void operator()(PGresult* r) const { PQclear(r); }
};
using ResultHandle = std::unique_ptr<PGresult, ResultCloser>;

[[noreturn]] void Fail(PGconn* conn, const PGresult* res, const std::string& what) {
  const char* state = res ? PQresultErrorField(res, PG_DIAG_SQLSTATE) : nullptr;
  const bool lost = PQstatus(conn) != CONNECTION_OK;
  const std::string message =
      lost ? "the connection to the PostgreSQL server was lost (" +
                 FirstLine(PQerrorMessage(conn)) + ")"
           : FirstLine(res ? PQresultErrorMessage(res) : PQerrorMessage(conn));
  // SQLSTATE class 23: integrity constraint violation
  throw DbError(what + ": " + message, state != nullptr && std::strncmp(state, "23", 2) == 0, lost);
}

// a result that is neither a command's nor a query's is an error
ResultHandle Checked(PGconn* conn, PGresult* raw, const std::string& what) {
  ResultHandle res(raw);
  const ExecStatusType st = res ? PQresultStatus(res.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) Fail(conn, res.get(), what);
  return res;
}

class PgStatement final : public StatementBackend {
 public:
  PgStatement(PGconn* conn, std::string name, std::string sql, int params)
      : conn_(conn), name_(std::move(name)), sql_(std::move(sql)) {
    values_.resize(static_cast<std::size_t>(params));
    binary_.assign(static_cast<std::size_t>(params), 0);
  }
  // the server keeps a prepared statement until the session ends: given back with its owner
  ~PgStatement() override {
    res_.reset();
    if (PQstatus(conn_) == CONNECTION_OK && PQtransactionStatus(conn_) != PQTRANS_INERROR) {
      PQclear(PQexec(conn_, ("DEALLOCATE " + name_).c_str()));
    }
  }
  PgStatement(const PgStatement&) = delete;
  PgStatement& operator=(const PgStatement&) = delete;

  void Bind(int i, int64_t v) override { Set(i, std::to_string(v), false); }
  void Bind(int i, double v) override {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    std::string text(buf, r.ptr);
    if (text == "inf") text = "Infinity";
    if (text == "-inf") text = "-Infinity";
    if (text == "nan" || text == "-nan") text = "NaN";
    Set(i, std::move(text), false);
  }
  void Bind(int i, std::string_view v) override { Set(i, std::string(v), false); }
  void Bind(int i, std::span<const uint8_t> blob) override {
    Set(i, std::string(reinterpret_cast<const char*>(blob.data()), blob.size()), true);
  }
  void BindNull(int i) override {
    Index(i);
    values_[static_cast<std::size_t>(i - 1)].reset();
    binary_[static_cast<std::size_t>(i - 1)] = 0;
  }

  bool Step() override {
    if (!res_) {
      std::vector<const char*> values(values_.size());
      std::vector<int> lengths(values_.size());
      for (std::size_t k = 0; k < values_.size(); ++k) {
        values[k] = values_[k] ? values_[k]->data() : nullptr;
        lengths[k] = values_[k] ? static_cast<int>(values_[k]->size()) : 0;
      }
      res_ = Checked(conn_,
                     PQexecPrepared(conn_, name_.c_str(), static_cast<int>(values.size()),
                                    values.data(), lengths.data(), binary_.data(), 0),
                     "cannot run '" + sql_.substr(0, 60) + "'");
      row_ = -1;
    }
    return ++row_ < PQntuples(res_.get());
  }
  void Reset() override {
    res_.reset();
    row_ = -1;
    for (auto& v : values_) v.reset();
    std::fill(binary_.begin(), binary_.end(), 0);
  }

  int ColumnCount() const override { return res_ ? PQnfields(res_.get()) : 0; }
  std::string ColumnName(int col) const override {
    const char* n = res_ ? PQfname(res_.get(), col) : nullptr;
    return n ? n : "";
  }
  ValueType Type(int col) const override {
    if (PQgetisnull(res_.get(), row_, col)) return ValueType::kNull;
    switch (PQftype(res_.get(), col)) {
      case kBoolOid:
      case kInt2Oid:
      case kInt4Oid:
      case kInt8Oid:
      case kOidOid:
        return ValueType::kInteger;
      case kFloat4Oid:
      case kFloat8Oid:
      case kNumericOid:
        return ValueType::kReal;
      case kByteaOid:
        return ValueType::kBlob;
      default:
        return ValueType::kText;
    }
  }
  int64_t Int(int col) const override {
    const char* v = PQgetvalue(res_.get(), row_, col);
    if (v[0] == 't') return 1;
    if (v[0] == 'f') return 0;
    return std::strtoll(v, nullptr, 10);
  }
  double Double(int col) const override {
    return std::strtod(PQgetvalue(res_.get(), row_, col), nullptr);
  }
  std::string_view TextView(int col) const override {
    return {PQgetvalue(res_.get(), row_, col),
            static_cast<std::size_t>(PQgetlength(res_.get(), row_, col))};
  }
  std::vector<uint8_t> Blob(int col) const override {
    const std::string_view hex = TextView(col);
    if (hex.size() < 2 || hex[0] != '\\' || hex[1] != 'x') return {};
    std::vector<uint8_t> out((hex.size() - 2) / 2);
    for (std::size_t k = 0; k < out.size(); ++k) {
      out[k] = static_cast<uint8_t>(HexDigit(hex[2 + 2 * k]) * 16 + HexDigit(hex[3 + 2 * k]));
    }
    return out;
  }

 private:
  std::size_t Index(int i) const {
    if (i < 1 || i > static_cast<int>(values_.size())) {
      throw DbError("bind: parameter " + std::to_string(i) + " of '" + sql_.substr(0, 60) +
                        "' does not exist",
                    false);
    }
    return static_cast<std::size_t>(i - 1);
  }
  void Set(int i, std::string v, bool binary) {
    const std::size_t k = Index(i);
    values_[k] = std::move(v);
    binary_[k] = binary ? 1 : 0;
  }

  PGconn* conn_;
  std::string name_;
  std::string sql_;
  std::vector<std::optional<std::string>> values_;
  std::vector<int> binary_;
  ResultHandle res_;
  int row_ = -1;
};

class PgConnection final : public Connection {
 public:
  explicit PgConnection(PGconn* conn) : conn_(conn) {
    // the server's notices ("there is no transaction in progress") are not the user's business
    PQsetNoticeProcessor(
        conn_, [](void*, const char*) {}, nullptr);
  }
  ~PgConnection() override { PQfinish(conn_); }
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  Dialect dialect() const override { return Dialect::kPostgres; }
  std::unique_ptr<StatementBackend> Prepare(std::string_view sql) override {
    std::string text = Translate(sql);
    std::string name = "s" + std::to_string(++statements_);
    Checked(conn_, PQprepare(conn_, name.c_str(), text.c_str(), 0, nullptr),
            "cannot prepare '" + text.substr(0, 60) + "'");
    ResultHandle d =
        Checked(conn_, PQdescribePrepared(conn_, name.c_str()), "cannot describe a statement");
    const int params = PQnparams(d.get());
    return std::make_unique<PgStatement>(conn_, std::move(name), std::move(text), params);
  }
  void Exec(const std::string& sql) override {
    Checked(conn_, PQexec(conn_, sql.c_str()), "cannot run '" + sql.substr(0, 60) + "'");
  }
  int64_t LastInsertId() override {
    ResultHandle r = Checked(conn_, PQexec(conn_, "SELECT lastval()"), "lastval");
    return std::strtoll(PQgetvalue(r.get(), 0, 0), nullptr, 10);
  }
  void Begin() override { Exec("BEGIN"); }
  void RollbackQuietly() noexcept override {
    if (PQstatus(conn_) == CONNECTION_OK) PQclear(PQexec(conn_, "ROLLBACK"));
  }

 private:
  PGconn* conn_;
  int statements_ = 0;
};

}  // namespace

bool IsPostgresUrl(std::string_view location) {
  return location.starts_with("postgresql://") || location.starts_with("postgres://");
}

namespace {
// one URL's password masked: `user:secret@` and `password=secret`
std::string MaskOne(std::string s) {
  const std::size_t scheme = s.find("://") + 3;
  const std::size_t end = s.find_first_of("/?", scheme);
  const std::size_t at = s.rfind('@', end == std::string::npos ? s.size() : end);
  if (at != std::string::npos && at > scheme) {
    const std::size_t colon = s.find(':', scheme);
    if (colon != std::string::npos && colon < at) s.replace(colon + 1, at - colon - 1, "***");
  }
  for (std::size_t p = s.find("password="); p != std::string::npos;
       p = s.find("password=", p + 1)) {
    const std::size_t v = p + 9;
    const std::size_t e = s.find('&', v);
    s.replace(v, (e == std::string::npos ? s.size() : e) - v, "***");
  }
  return s;
}
}  // namespace

std::string MaskPassword(std::string_view text) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    const std::size_t a = std::min(text.find("postgresql://", i), text.find("postgres://", i));
    if (a == std::string_view::npos) break;
    std::size_t b = a;
    while (b < text.size() && text[b] != ' ' && text[b] != '\n' && text[b] != '\t' &&
           text[b] != '\'' && text[b] != '"') {
      ++b;
    }
    out.append(text.substr(i, a - i));
    out += MaskOne(std::string(text.substr(a, b - a)));
    i = b;
  }
  out.append(text.substr(std::min(i, text.size())));
  return out;
}

core::Result<std::unique_ptr<Connection>> OpenPostgres(const std::string& url) {
  using R = core::Result<std::unique_ptr<Connection>>;
  PGconn* conn = PQconnectdb(url.c_str());
  if (conn == nullptr) return R::Error("out of memory connecting to PostgreSQL");
  if (PQstatus(conn) != CONNECTION_OK) {
    std::string message = FirstLine(PQerrorMessage(conn));
    PQfinish(conn);
    return R::Error(message);
  }
  return R::Ok(std::make_unique<PgConnection>(conn));
}

}  // namespace binpick::storage::internal
