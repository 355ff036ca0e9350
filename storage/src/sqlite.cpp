// SPDX-License-Identifier: Apache-2.0
// RAII seam over sqlite3: open, prepare, exec and error reporting.
#include "plumb/storage/sqlite.hpp"

#include <string>

namespace plumb::storage {

bool is_storage_fault(int code) noexcept {
  switch (code & 0xff) {
    case SQLITE_FULL:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_CANTOPEN:
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_PROTOCOL:
    case SQLITE_PERM:
    case SQLITE_NOMEM:
      return true;
    default:
      return false;
  }
}

std::string Stmt::col_text(int i) const {
  const auto* p = sqlite3_column_text(s_.get(), i);
  if (p == nullptr) return {};
  return {reinterpret_cast<const char*>(p),
          static_cast<std::size_t>(sqlite3_column_bytes(s_.get(), i))};
}

SqlResult<Db> Db::open(const std::string& path, int flags, const std::string& vfs) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, vfs.empty() ? nullptr : vfs.c_str());
  Db db;
  db.db_.reset(raw);
  if (rc != SQLITE_OK) {
    std::string msg = "open " + path + ": ";
    msg += raw != nullptr ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    const int ext = raw != nullptr ? sqlite3_extended_errcode(raw) : rc;
    return sql_fail(ext, std::move(msg));
  }
  sqlite3_extended_result_codes(raw, 1);
  return db;
}

SqlError Db::error(std::string_view what) const {
  std::string msg(what);
  msg += ": ";
  msg += db_ ? sqlite3_errmsg(db_.get()) : "no connection";
  return SqlError{db_ ? sqlite3_extended_errcode(db_.get()) : SQLITE_MISUSE, std::move(msg)};
}

SqlStatus Db::exec(const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_.get(), sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg =
        std::string("exec '") + sql + "': " + (err != nullptr ? err : sqlite3_errstr(rc));
    sqlite3_free(err);
    return sql_fail(sqlite3_extended_errcode(db_.get()), std::move(msg));
  }
  return {};
}

SqlResult<Stmt> Db::prepare(std::string_view sql, bool persistent) {
  sqlite3_stmt* raw = nullptr;
  const int rc = sqlite3_prepare_v3(db_.get(), sql.data(), static_cast<int>(sql.size()),
                                    persistent ? SQLITE_PREPARE_PERSISTENT : 0, &raw, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_finalize(raw);
    return unexpected(error("prepare '" + std::string(sql) + "'"));
  }
  return Stmt(raw);
}

SqlResult<std::int64_t> Db::query_int(const char* sql) {
  auto st = prepare(sql, false);
  if (!st) return unexpected(std::move(st).error());
  const int rc = st->step();
  if (rc == SQLITE_ROW) return st->col_int(0);
  if (rc == SQLITE_DONE) return std::int64_t{0};
  return unexpected(error(std::string("query '") + sql + "'"));
}

SqlResult<std::string> Db::query_text(const char* sql) {
  auto st = prepare(sql, false);
  if (!st) return unexpected(std::move(st).error());
  const int rc = st->step();
  if (rc == SQLITE_ROW) return st->col_text(0);
  if (rc == SQLITE_DONE) return std::string{};
  return unexpected(error(std::string("query '") + sql + "'"));
}

SqlStatus Db::run(Stmt& st, std::string_view what) {
  const int rc = st.step();
  if (rc != SQLITE_DONE && rc != SQLITE_ROW) {
    auto e = error(what);
    st.reset();
    return unexpected(std::move(e));
  }
  st.reset();
  return {};
}

Transaction::~Transaction() {
  if (open_) sqlite3_exec(db_->get(), "ROLLBACK", nullptr, nullptr, nullptr);
}

SqlStatus Transaction::begin_immediate() {
  auto st = db_->exec("BEGIN IMMEDIATE");
  if (st) open_ = true;
  return st;
}

SqlStatus Transaction::commit() {
  auto st = db_->exec("COMMIT");
  // A failed COMMIT may leave the transaction open (SQLITE_BUSY) or already rolled back
  // (I/O errors roll back automatically); the destructor's ROLLBACK is harmless either way.
  if (st) open_ = false;
  return st;
}

}  // namespace plumb::storage
