// Store::CopyFrom and Store::ContentDigest: a whole store, table by table, between back ends.
#include <openssl/evp.h>

#include <algorithm>
#include <charconv>
#include <numeric>

#include "core/error.h"
#include "storage/database.h"
#include "storage/store.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using core::Result;
using internal::Connection;
using internal::DbError;
using internal::Statement;
using internal::Transaction;
using internal::ValueType;

namespace {

// every table of schema 13, parents before children; `page` is the integer column a table is
// read in ranges of (so a table of millions of rows never sits in memory whole), `order` its
// primary key
struct TableSpec {
  const char* name;
  const char* order;
  const char* page;  // nullptr: read at once (small tables)
  int64_t step;
};
constexpr TableSpec kTables[] = {
    {"store_info", "key", nullptr, 0},
    {"parts", "id", "id", 64},
    {"grippers", "id", "id", 256},
    {"cells", "id", "id", 256},
    {"grasps", "part_id, idx", "part_id", 4},
    {"models", "id", "id", 16},
    {"bins", "id", "id", 1000},
    {"trials", "id", "id", 1000},
    {"sensor_data", "trial_id", "trial_id", 200},
    {"segments", "trial_id, idx", "trial_id", 200},
    {"part_poses", "trial_id, idx", "trial_id", 500},
    {"candidates", "trial_id, idx", "trial_id", 50},
    {"candidate_packs", "trial_id", "trial_id", 200},
    {"contacts", "trial_id, idx", "trial_id", 1000},
    {"label_changes", "id", "id", 5000},
    {"model_training_set", "model_id, trial_id", "model_id", 1},
    {"predictions", "model_id, trial_id", "model_id", 1},
    {"jobs", "name", nullptr, 0},
    {"job_piles", "job, pile", nullptr, 0},
};

// store_info keys that describe the back end, not the store's content
bool BackEndKey(std::string_view key) { return key == "application" || key == "schema_version"; }

// label_changes refers to later rows of itself (an entry is undone by a later one): those
// columns are copied in a second pass, once every row exists
bool DeferredColumn(std::string_view table, std::string_view column) {
  return table == "label_changes" && (column == "undone_by" || column == "redoes");
}

// calls `row` for each row of `t`, in primary-key order, page by page
template <typename F>
void ForEachRow(Connection* db, const TableSpec& t, F&& row) {
  const std::string base = std::string("SELECT * FROM ") + t.name;
  if (t.page == nullptr) {
    Statement s(db, base + " ORDER BY " + t.order);
    while (s.Step()) row(s);
    return;
  }
  Statement range(db,
                  std::string("SELECT min(") + t.page + "), max(" + t.page + ") FROM " + t.name);
  range.Step();
  if (range.IsNull(0)) return;
  const int64_t lo = range.Int(0);
  const int64_t hi = range.Int(1);
  range.Reset();
  Statement s(db, base + " WHERE " + t.page + " >= ? AND " + t.page + " < ? ORDER BY " + t.order);
  for (int64_t from = lo; from <= hi; from += t.step) {
    s.Bind(1, from).Bind(2, from + t.step);
    while (s.Step()) row(s);
    s.Reset();
  }
}

void Digest(EVP_MD_CTX* ctx, std::string_view bytes) {
  if (EVP_DigestUpdate(ctx, bytes.data(), bytes.size()) != 1)
    throw std::runtime_error("OpenSSL could not compute SHA-256");
}

// one value in a form equal on both back ends: its storage class and its exact value
void DigestValue(EVP_MD_CTX* ctx, const Statement& s, int col) {
  char buf[40];
  switch (s.Type(col)) {
    case ValueType::kNull:
      Digest(ctx, "N;");
      return;
    case ValueType::kInteger: {
      const auto r = std::to_chars(buf, buf + sizeof buf, s.Int(col));
      Digest(ctx, "I");
      Digest(ctx, std::string_view(buf, static_cast<std::size_t>(r.ptr - buf)));
      Digest(ctx, ";");
      return;
    }
    case ValueType::kReal: {
      // a zero's sign does not count: SQLite keeps none (it writes 0.0 and -0.0 as integer 0)
      const double v = s.Double(col);
      const auto r = std::to_chars(buf, buf + sizeof buf, v == 0.0 ? 0.0 : v);
      Digest(ctx, "R");
      Digest(ctx, std::string_view(buf, static_cast<std::size_t>(r.ptr - buf)));
      Digest(ctx, ";");
      return;
    }
    case ValueType::kText: {
      const std::string_view text = s.TextView(col);
      Digest(ctx, "T" + std::to_string(text.size()) + ":");
      Digest(ctx, text);
      return;
    }
    case ValueType::kBlob: {
      const std::vector<uint8_t> blob = s.Blob(col);
      Digest(ctx, "B" + std::to_string(blob.size()) + ":");
      Digest(ctx, std::string_view(reinterpret_cast<const char*>(blob.data()), blob.size()));
      return;
    }
  }
}

// the result's columns in name order (the back ends order a table's columns differently)
std::vector<int> ByName(const Statement& s) {
  std::vector<int> cols(static_cast<std::size_t>(s.ColumnCount()));
  std::iota(cols.begin(), cols.end(), 0);
  std::sort(cols.begin(), cols.end(),
            [&](int a, int b) { return s.ColumnName(a) < s.ColumnName(b); });
  return cols;
}

void BindValue(Statement& to, int i, const Statement& from, int col) {
  switch (from.Type(col)) {
    case ValueType::kNull:
      to.BindNull(i);
      return;
    case ValueType::kInteger:
      to.Bind(i, from.Int(col));
      return;
    case ValueType::kReal:
      to.Bind(i, from.Double(col));
      return;
    case ValueType::kText:
      to.Bind(i, from.TextView(col));
      return;
    case ValueType::kBlob:
      to.Bind(i, from.Blob(col));
      return;
  }
}

// copies one table's rows; returns how many
int64_t CopyTable(Connection* from, Connection* to, const TableSpec& t,
                  const std::function<void(std::string_view, int64_t)>& progress) {
  std::optional<Statement> insert;
  std::optional<Statement> deferred;
  std::vector<int> columns;       // source columns written by the INSERT
  std::vector<int> late_columns;  // source columns written by the second pass
  int id_column = -1;
  int64_t rows = 0;
  std::vector<std::pair<int64_t, std::vector<std::optional<int64_t>>>> late_values;
  ForEachRow(from, t, [&](Statement& s) {
    if (!insert) {
      std::string names;
      std::string marks;
      std::string sets;
      for (int c = 0; c < s.ColumnCount(); ++c) {
        const std::string n = s.ColumnName(c);
        if (n == "id") id_column = c;
        if (DeferredColumn(t.name, n)) {
          sets += (sets.empty() ? "" : ", ") + n + " = ?";
          late_columns.push_back(c);
          continue;
        }
        names += (names.empty() ? "" : ", ") + n;
        marks += marks.empty() ? "?" : ", ?";
        columns.push_back(c);
      }
      insert.emplace(
          to, std::string("INSERT INTO ") + t.name + " (" + names + ") VALUES (" + marks + ")");
      if (!late_columns.empty()) {
        BINPICK_DEMAND(id_column >= 0);
        deferred.emplace(to, std::string("UPDATE ") + t.name + " SET " + sets + " WHERE id = ?");
      }
    }
    if (t.name == std::string_view("store_info") && BackEndKey(s.TextView(0))) return;
    for (std::size_t k = 0; k < columns.size(); ++k)
      BindValue(*insert, static_cast<int>(k) + 1, s, columns[k]);
    insert->Run();
    if (!late_columns.empty()) {
      std::vector<std::optional<int64_t>> v;
      for (int c : late_columns) v.push_back(s.OptInt(c));
      late_values.emplace_back(s.Int(id_column), std::move(v));
    }
    if (++rows % 1000 == 0 && progress) progress(t.name, rows);
  });
  for (const auto& [id, values] : late_values) {
    for (std::size_t k = 0; k < values.size(); ++k)
      deferred->Bind(static_cast<int>(k) + 1, values[k]);
    deferred->Bind(static_cast<int>(values.size()) + 1, id);
    deferred->Run();
  }
  if (progress) progress(t.name, rows);
  return rows;
}

}  // namespace

Result<CopyReport> Store::CopyFrom(const Store& source,
                                   const std::function<void(std::string_view, int64_t)>& progress) {
  using R = Result<CopyReport>;
  Connection* to = impl_->raw();
  {
    Statement held(to,
                   "SELECT (SELECT count(*) FROM trials) + (SELECT count(*) FROM parts) + "
                   "(SELECT count(*) FROM grippers) + (SELECT count(*) FROM cells) + "
                   "(SELECT count(*) FROM models) + "
                   "(SELECT count(*) FROM jobs)");
    held.Step();
    if (held.Int(0) > 0) {
      return R::Error(impl_->path.string() +
                      " is not empty; copy writes into a new or empty store only");
    }
  }
  CopyReport report;
  try {
    Transaction tx(to);
    // the new store's own description gives way to the source's (its time, its histogram layout)
    internal::Exec(to, "DELETE FROM store_info WHERE key NOT IN ('application', 'schema_version')");
    for (const TableSpec& t : kTables) {
      report.rows.emplace_back(t.name, CopyTable(source.impl_->raw(), to, t, progress));
    }
    if (impl_->dialect() == internal::Dialect::kPostgres) {
      // ids were copied as they were: each identity continues after the largest
      for (const char* table :
           {"parts", "grippers", "cells", "models", "trials", "label_changes"}) {
        internal::Exec(to, std::string("SELECT setval(pg_get_serial_sequence('") + table +
                               "', 'id'), coalesce((SELECT max(id) FROM " + table +
                               "), 1), (SELECT max(id) FROM " + table + ") IS NOT NULL)");
      }
    }
    tx.Commit();
  } catch (const DbError& e) {
    return R::Error("copy into " + impl_->path.string() +
                    " failed, nothing was written: " + e.what());
  }
  impl_->layout = source.impl_->layout;
  return R::Ok(std::move(report));
}

std::vector<std::pair<std::string, std::string>> Store::TableDigests() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const TableSpec& t : kTables) {
    std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
    if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
      throw std::runtime_error("OpenSSL could not compute SHA-256");
    std::vector<int> cols;
    ForEachRow(impl_->raw(), t, [&](Statement& s) {
      if (cols.empty()) {
        cols = ByName(s);
        for (int c : cols) Digest(ctx.get(), s.ColumnName(c) + ",");
        Digest(ctx.get(), "\n");
      }
      if (t.name == std::string_view("store_info") && BackEndKey(s.TextView(0))) return;
      for (int c : cols) DigestValue(ctx.get(), s, c);
      Digest(ctx.get(), "\n");
    });
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int size = 0;
    if (EVP_DigestFinal_ex(ctx.get(), digest, &size) != 1)
      throw std::runtime_error("OpenSSL could not compute SHA-256");
    out.emplace_back(t.name, internal::Hex(digest, size));
  }
  return out;
}

std::string Store::ContentDigest() const {
  std::string all;
  for (const auto& [table, digest] : TableDigests()) all += table + " " + digest + "\n";
  return Sha256Hex(all);
}

}  // namespace binpick::storage
