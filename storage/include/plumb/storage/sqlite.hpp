// SPDX-License-Identifier: Apache-2.0
// Thin RAII seam over the sqlite3 C API: move-only connection and statement handles, and
// one-call helpers that prepare, bind and step a one-off statement (Db::all_rows, ...).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "plumb/result.hpp"

namespace plumb::storage {

// An SQLite failure: code is the extended result code (SQLITE_FULL, SQLITE_IOERR_WRITE, ...).
using SqlError = BasicError<int>;
template <class T>
using SqlResult = Result<T, SqlError>;
using SqlStatus = Result<void, SqlError>;

inline Unexpected<SqlError> sql_fail(int code, std::string message) {
  return fail(code, std::move(message));
}

// True for errors that describe the medium or the file rather than our SQL: the writer
// keeps the data in memory and retries after these.
bool is_storage_fault(int code) noexcept;

// Bytes bound as a BLOB by Stmt::bind (a std::string_view binds as TEXT).
struct Blob {
  std::string_view bytes;
};

class Stmt {
 public:
  Stmt() = default;
  explicit Stmt(sqlite3_stmt* s) noexcept : s_(s) {}

  [[nodiscard]] sqlite3_stmt* get() const noexcept { return s_.get(); }
  explicit operator bool() const noexcept { return s_ != nullptr; }

  // Ready the statement for new bindings.
  void reset() noexcept {
    sqlite3_reset(s_.get());
    sqlite3_clear_bindings(s_.get());
  }
  void bind(int i, std::int64_t v) noexcept { sqlite3_bind_int64(s_.get(), i, v); }
  void bind(int i, int v) noexcept { sqlite3_bind_int64(s_.get(), i, v); }
  void bind(int i, double v) noexcept { sqlite3_bind_double(s_.get(), i, v); }
  void bind(int i, std::string_view v) noexcept {
    sqlite3_bind_text(s_.get(), i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void bind(int i, std::optional<std::int64_t> v) noexcept {
    if (v)
      bind(i, *v);
    else
      bind_null(i);
  }
  void bind(int i, std::optional<double> v) noexcept {
    if (v)
      bind(i, *v);
    else
      bind_null(i);
  }
  void bind_null(int i) noexcept { sqlite3_bind_null(s_.get(), i); }
  void bind_blob(int i, std::string_view v) noexcept {
    sqlite3_bind_blob(s_.get(), i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void bind(int i, Blob v) noexcept { bind_blob(i, v.bytes); }
  // Binds values to ?1, ?2, ... in order, each as bind(i, value) does.
  template <class... T>
  void bind_all(const T&... values) noexcept {
    [[maybe_unused]] int i = 0;
    (bind(++i, values), ...);
  }

  // SQLITE_ROW, SQLITE_DONE or an error code.
  int step() noexcept { return sqlite3_step(s_.get()); }

  [[nodiscard]] bool is_null(int i) const noexcept {
    return sqlite3_column_type(s_.get(), i) == SQLITE_NULL;
  }
  [[nodiscard]] std::int64_t col_int(int i) const noexcept {
    return sqlite3_column_int64(s_.get(), i);
  }
  [[nodiscard]] std::optional<std::int64_t> col_opt_int(int i) const noexcept {
    if (is_null(i)) return std::nullopt;
    return col_int(i);
  }
  [[nodiscard]] double col_double(int i) const noexcept {
    return sqlite3_column_double(s_.get(), i);
  }
  [[nodiscard]] std::string col_text(int i) const;

 private:
  struct Finalizer {
    void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
  };
  std::unique_ptr<sqlite3_stmt, Finalizer> s_;
};

class Db {
 public:
  Db() = default;

  // sqlite3_open_v2 with the given flags; vfs empty means the default VFS.
  static SqlResult<Db> open(const std::string& path, int flags, const std::string& vfs = {});

  [[nodiscard]] sqlite3* get() const noexcept { return db_.get(); }
  explicit operator bool() const noexcept { return db_ != nullptr; }
  void close() noexcept { db_.reset(); }

  // The connection's last error as a value, prefixed with what was attempted.
  [[nodiscard]] SqlError error(std::string_view what) const;

  SqlStatus exec(const char* sql);
  // Prepared with SQLITE_PREPARE_PERSISTENT: the writer keeps its statements for its life.
  SqlResult<Stmt> prepare(std::string_view sql, bool persistent = true);
  // First column of the first row of sql (no parameters).
  SqlResult<std::int64_t> query_int(const char* sql);
  SqlResult<std::string> query_text(const char* sql);
  // Step a statement that returns no rows; resets it afterwards.
  SqlStatus run(Stmt& st, std::string_view what);

  // One-off statements (not kept prepared). Each prepares sql, binds the values of `binds`
  // (a std::tuple, std::tuple{} for none) to ?1, ?2, ... in order and steps it. A failed
  // prepare returns prepare()'s error, a failed step error(what). For example:
  //   db.all_rows("SELECT name FROM sensors WHERE state=?1", std::tuple{std::string_view(s)},
  //               "sensors", [](const Stmt& row) { return row.col_text(0); });
  //
  // exec_bound: a statement that returns no rows (INSERT, UPDATE, DELETE).
  template <class... T>
  SqlStatus exec_bound(std::string_view sql, const std::tuple<T...>& binds, std::string_view what);
  // for_each_row: calls on_row(const Stmt&) for every row, reading its columns.
  template <class... T, class OnRow>
  SqlStatus for_each_row(std::string_view sql, const std::tuple<T...>& binds, std::string_view what,
                         OnRow&& on_row);
  // all_rows: every row made a value by to_value(const Stmt&), in the order of the query.
  template <class... T, class ToValue>
  auto all_rows(std::string_view sql, const std::tuple<T...>& binds, std::string_view what,
                ToValue&& to_value)
      -> SqlResult<std::vector<std::invoke_result_t<ToValue&, const Stmt&>>>;
  // first_row: the first row made a value by to_value(const Stmt&), or nullopt when the
  // query returns no row.
  template <class... T, class ToValue>
  auto first_row(std::string_view sql, const std::tuple<T...>& binds, std::string_view what,
                 ToValue&& to_value)
      -> SqlResult<std::optional<std::invoke_result_t<ToValue&, const Stmt&>>>;

 private:
  struct Closer {
    void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
  };
  std::unique_ptr<sqlite3, Closer> db_;

  // prepare(sql, false) with binds bound; the helpers above start with it.
  template <class... T>
  SqlResult<Stmt> prepare_bound(std::string_view sql, const std::tuple<T...>& binds) {
    auto st = prepare(sql, false);
    if (st) std::apply([&](const auto&... v) { st->bind_all(v...); }, binds);
    return st;
  }
};

template <class... T>
SqlStatus Db::exec_bound(std::string_view sql, const std::tuple<T...>& binds,
                         std::string_view what) {
  auto st = prepare_bound(sql, binds);
  if (!st) return unexpected(std::move(st).error());
  return run(*st, what);
}

template <class... T, class OnRow>
SqlStatus Db::for_each_row(std::string_view sql, const std::tuple<T...>& binds,
                           std::string_view what, OnRow&& on_row) {
  auto st = prepare_bound(sql, binds);
  if (!st) return unexpected(std::move(st).error());
  int rc;
  while ((rc = st->step()) == SQLITE_ROW) on_row(std::as_const(*st));
  if (rc != SQLITE_DONE) return unexpected(error(what));
  return {};
}

template <class... T, class ToValue>
auto Db::all_rows(std::string_view sql, const std::tuple<T...>& binds, std::string_view what,
                  ToValue&& to_value)
    -> SqlResult<std::vector<std::invoke_result_t<ToValue&, const Stmt&>>> {
  std::vector<std::invoke_result_t<ToValue&, const Stmt&>> out;
  auto done =
      for_each_row(sql, binds, what, [&](const Stmt& row) { out.push_back(to_value(row)); });
  if (!done) return unexpected(std::move(done).error());
  return out;
}

template <class... T, class ToValue>
auto Db::first_row(std::string_view sql, const std::tuple<T...>& binds, std::string_view what,
                   ToValue&& to_value)
    -> SqlResult<std::optional<std::invoke_result_t<ToValue&, const Stmt&>>> {
  using Value = std::invoke_result_t<ToValue&, const Stmt&>;
  auto st = prepare_bound(sql, binds);
  if (!st) return unexpected(std::move(st).error());
  const int rc = st->step();
  if (rc == SQLITE_ROW) return std::optional<Value>(to_value(std::as_const(*st)));
  if (rc != SQLITE_DONE) return unexpected(error(what));
  return std::optional<Value>();
}

// A transaction that rolls back unless commit() succeeded.
class Transaction {
 public:
  explicit Transaction(Db& db) noexcept : db_(&db) {}
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  SqlStatus begin_immediate();
  SqlStatus commit();

 private:
  Db* db_;
  bool open_ = false;
};

}  // namespace plumb::storage
