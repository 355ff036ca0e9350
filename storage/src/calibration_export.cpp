// SPDX-License-Identifier: Apache-2.0
// The calibration export next to the database (docs/storage.md §6): written after every
// calibration change, versioned so that it is never replaced by one that holds fewer
// calibrations, and read back into a new database after a corrupt one was moved aside.
#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "calibration_row.hpp"
#include "plumb/result.hpp"
#include "plumb/time.hpp"
#include "plumb/time_text.hpp"
#include "plumb/unique_fd.hpp"
#include "writer_db.hpp"

namespace plumb::storage {
namespace {

using json = nlohmann::json;

// Numbered predecessors kept: <export>.1 (the one just replaced) ... <export>.5 (oldest).
constexpr int kExportsKept = 5;
constexpr const char* kFormat = "plumb-calibrations";
constexpr int kFormatVersion = 1;

// Writes bytes to path atomically: temp file, fsync, rename, fsync of the directory. The
// error names the step that failed and its errno text (ENOSPC, EROFS, EACCES, ...).
Result<void> write_file_durably(const std::filesystem::path& path, const std::string& bytes) {
  auto tmp = path;
  tmp += ".tmp";
  const auto failed = [](const char* step, const std::filesystem::path& p) {
    const int e = errno;
    return fail(Errc::io_error, fmt::format("{} {}: {}", step, p.string(), std::strerror(e)));
  };
  {
    UniqueFd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (!fd.valid()) return failed("cannot create", tmp);
    std::size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = ::write(fd.get(), bytes.data() + off, bytes.size() - off);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return failed("cannot write", tmp);
      off += static_cast<std::size_t>(n);
    }
    if (::fsync(fd.get()) != 0) return failed("cannot fsync", tmp);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) return failed("cannot rename onto", path);
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  // The rename is durable only once the directory is synced; a failure here is reported too.
  UniqueFd dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!dfd.valid()) return failed("cannot open directory", dir);
  if (::fsync(dfd.get()) != 0) return failed("cannot fsync directory", dir);
  return {};
}

std::filesystem::path numbered(const std::filesystem::path& p, int n) {
  auto q = p;
  q += "." + std::to_string(n);
  return q;
}

std::string utc_stamp() { return format_compact_utc(utc_ns()); }

// The export's document, or a discarded value when the file is missing or not an export.
json read_export(const std::filesystem::path& p) {
  std::ifstream in(p);
  if (!in) return json(json::value_t::discarded);
  std::stringstream ss;
  ss << in.rdbuf();
  json doc = json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || doc.value("format", "") != kFormat ||
      !doc.contains("calibrations") || !doc["calibrations"].is_array()) {
    return json(json::value_t::discarded);
  }
  return doc;
}

std::size_t calibration_count(const json& doc) {
  return doc.is_discarded() ? 0 : doc["calibrations"].size();
}

}  // namespace

SqlResult<std::string> Writer::Impl::export_calibrations(const std::filesystem::path& json_path) {
  json doc;
  doc["format"] = kFormat;
  doc["version"] = kFormatVersion;
  doc["exported_utc_ns"] = plumb::utc_ns();
  auto cals = db.prepare(
      "SELECT c.id, s.name, c.model, c.parameters_json, c.provenance_json, c.applied_by, "
      "c.applied_utc_ns FROM calibrations c JOIN sensors s ON s.id = c.sensor ORDER BY c.id",
      false);
  if (!cals) return unexpected(std::move(cals).error());
  doc["calibrations"] = json::array();
  while (cals->step() == SQLITE_ROW) {
    doc["calibrations"].push_back({{"id", cals->col_int(0)},
                                   {"sensor_id", cals->col_text(1)},
                                   {"model", cals->col_text(2)},
                                   {"parameters", json::parse(cals->col_text(3), nullptr, false)},
                                   {"provenance", json::parse(cals->col_text(4), nullptr, false)},
                                   {"applied_by", cals->col_text(5)},
                                   {"applied_utc_ns", cals->col_int(6)}});
  }
  auto acts = db.prepare(
      "SELECT a.id, s.name, a.calibration, a.activated_by, a.utc_ns, a.reason FROM "
      "calibration_activations a JOIN sensors s ON s.id = a.sensor ORDER BY a.id",
      false);
  if (!acts) return unexpected(std::move(acts).error());
  doc["activations"] = json::array();
  while (acts->step() == SQLITE_ROW) {
    doc["activations"].push_back({{"id", acts->col_int(0)},
                                  {"sensor_id", acts->col_text(1)},
                                  {"calibration_id", acts->col_int(2)},
                                  {"activated_by", acts->col_text(3)},
                                  {"utc_ns", acts->col_int(4)},
                                  {"reason", acts->col_text(5)}});
  }
  // Versions: the file about to be replaced becomes <export>.1, .1 becomes .2, ... and the
  // oldest beyond kExportsKept goes. An export that would hold fewer calibrations than the
  // current file (a new database whose restore failed) never replaces it in the rotation:
  // the current file is set aside as <export>.kept-<UTC>, which plumbd never deletes.
  std::string note;
  std::error_code ec;
  if (std::filesystem::exists(json_path, ec)) {
    const std::size_t held = calibration_count(read_export(json_path));
    const std::size_t now = doc["calibrations"].size();
    if (now < held) {
      auto kept = json_path;
      kept += ".kept-" + utc_stamp();
      for (int i = 1; std::filesystem::exists(kept, ec); ++i) {
        kept = json_path;
        kept += ".kept-" + utc_stamp() + "-" + std::to_string(i);
      }
      std::filesystem::rename(json_path, kept, ec);
      if (ec) {
        return sql_fail(SQLITE_IOERR, "calibration export " + json_path.string() + " holds " +
                                          std::to_string(held) + " calibrations, the database " +
                                          std::to_string(now) + ", and it cannot be set aside (" +
                                          ec.message() + "): not replaced");
      }
      note = "calibration export " + json_path.string() + " held " + std::to_string(held) +
             " calibrations, the database only " + std::to_string(now) + ": kept as " +
             kept.string();
    } else {
      std::filesystem::remove(numbered(json_path, kExportsKept), ec);
      for (int i = kExportsKept - 1; i >= 1; --i) {
        if (std::filesystem::exists(numbered(json_path, i), ec))
          std::filesystem::rename(numbered(json_path, i), numbered(json_path, i + 1), ec);
      }
      std::filesystem::rename(json_path, numbered(json_path, 1), ec);
    }
  }
  if (auto w = write_file_durably(json_path, doc.dump(2) + "\n"); !w) {
    return sql_fail(SQLITE_IOERR, "calibration export: " + w.error().message);
  }
  return note;
}

void Writer::Impl::restore_calibrations(const std::filesystem::path& json_path,
                                        RecoveryReport& report) {
  // The usable export with the most calibrations: the current file, its numbered
  // predecessors and any kept aside (ties: the current file first, then the newest).
  std::vector<std::filesystem::path> candidates{json_path};
  for (int i = 1; i <= kExportsKept; ++i) candidates.push_back(numbered(json_path, i));
  std::error_code ec;
  const auto dir = json_path.has_parent_path() ? json_path.parent_path() : ".";
  const std::string kept_prefix = json_path.filename().string() + ".kept-";
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().filename().string().rfind(kept_prefix, 0) == 0) candidates.push_back(e.path());
  }
  json best(json::value_t::discarded);
  for (const auto& c : candidates) {
    json doc = read_export(c);
    if (doc.is_discarded()) continue;
    if (best.is_discarded() || calibration_count(doc) > calibration_count(best)) {
      best = std::move(doc);
      report.restored_from = c;
    }
  }
  if (best.is_discarded()) {
    report.problem = "no usable calibration export (" + json_path.string() + " and " +
                     std::to_string(kExportsKept) + " predecessors missing or unreadable)";
    return;
  }
  if (best.value("version", 0) != kFormatVersion) {
    report.problem = report.restored_from.string() + ": export version " +
                     std::to_string(best.value("version", 0)) + " is not " +
                     std::to_string(kFormatVersion);
    report.restored_from.clear();
    return;
  }
  std::set<std::string> unrestored;
  std::map<std::int64_t, std::string> restored;  // calibration id -> sensor
  Transaction tx(db);
  if (auto st = tx.begin_immediate(); !st) {
    report.problem = st.error().message;
    report.restored_from.clear();
    return;
  }
  auto ins_cal = db.prepare(
      "INSERT INTO calibrations(id, sensor, model, parameters_json, provenance_json, applied_by, "
      "applied_utc_ns) VALUES(?1,?2,?3,?4,?5,?6,?7)",
      false);
  auto ins_act = db.prepare(
      "INSERT INTO calibration_activations(id, sensor, calibration, activated_by, utc_ns, reason) "
      "VALUES(?1,?2,?3,?4,?5,?6)",
      false);
  if (!ins_cal || !ins_act) {
    report.problem = !ins_cal ? ins_cal.error().message : ins_act.error().message;
    report.restored_from.clear();
    return;
  }
  std::vector<std::string> problems;
  for (const auto& c : best["calibrations"]) {
    const std::string sensor =
        c.is_object() && c.contains("sensor_id") && c["sensor_id"].is_string()
            ? c["sensor_id"].get<std::string>()
            : std::string();
    const bool valid = !sensor.empty() && c.contains("id") && c["id"].is_number_integer() &&
                       c["id"].get<std::int64_t>() > 0 && c.contains("model") &&
                       c["model"].is_string() && c.contains("parameters") &&
                       c["parameters"].is_array() && c.contains("applied_utc_ns") &&
                       c["applied_utc_ns"].is_number_integer();
    if (!valid) {
      if (!sensor.empty()) unrestored.insert(sensor);
      problems.push_back("calibration entry not usable: " + c.dump().substr(0, 120));
      continue;
    }
    auto key = sensor_key(sensor);
    if (!key) {
      unrestored.insert(sensor);
      problems.push_back(key.error().message);
      continue;
    }
    const std::int64_t id = c["id"].get<std::int64_t>();
    const json& prov = c.contains("provenance") ? c["provenance"] : json::object();
    ins_cal->reset();
    ins_cal->bind(1, id);
    ins_cal->bind(2, *key);
    ins_cal->bind(3, std::string_view(c["model"].get_ref<const std::string&>()));
    const std::string pj = c["parameters"].dump();
    ins_cal->bind(4, std::string_view(pj));
    const std::string vj = prov.is_discarded() || prov.is_null() ? "{}" : prov.dump();
    ins_cal->bind(5, std::string_view(vj));
    const std::string by = c.value("applied_by", std::string("unknown (restored)"));
    ins_cal->bind(6, std::string_view(by));
    ins_cal->bind(7, c["applied_utc_ns"].get<std::int64_t>());
    if (auto st = db.run(*ins_cal, "restore calibration"); !st) {
      unrestored.insert(sensor);
      problems.push_back(st.error().message);
      continue;
    }
    restored[id] = sensor;
    ++report.calibrations_restored;
  }
  const json acts = best.contains("activations") && best["activations"].is_array()
                        ? best["activations"]
                        : json::array();
  for (const auto& a : acts) {
    const std::string sensor =
        a.is_object() && a.contains("sensor_id") && a["sensor_id"].is_string()
            ? a["sensor_id"].get<std::string>()
            : std::string();
    const bool valid = !sensor.empty() && a.contains("id") && a["id"].is_number_integer() &&
                       a.contains("calibration_id") && a["calibration_id"].is_number_integer() &&
                       a.contains("utc_ns") && a["utc_ns"].is_number_integer();
    const std::int64_t cal = valid ? a["calibration_id"].get<std::int64_t>() : -1;
    // An activation of a calibration that did not come back would point at nothing.
    const bool target_ok = cal == 0 || (restored.count(cal) != 0 && restored[cal] == sensor);
    if (!valid || !target_ok) {
      if (!sensor.empty()) unrestored.insert(sensor);
      problems.push_back("activation entry not usable: " + a.dump().substr(0, 120));
      continue;
    }
    auto key = sensor_key(sensor);
    if (!key) {
      unrestored.insert(sensor);
      continue;
    }
    ins_act->reset();
    ins_act->bind(1, a["id"].get<std::int64_t>());
    ins_act->bind(2, *key);
    ins_act->bind(3, cal);
    const std::string by = a.value("activated_by", std::string("unknown (restored)"));
    ins_act->bind(4, std::string_view(by));
    ins_act->bind(5, a["utc_ns"].get<std::int64_t>());
    const std::string why = a.value("reason", std::string());
    ins_act->bind(6, std::string_view(why));
    if (auto st = db.run(*ins_act, "restore activation"); !st) {
      unrestored.insert(sensor);
      problems.push_back(st.error().message);
      continue;
    }
    ++report.activations_restored;
  }
  if (auto st = tx.commit(); !st) {
    on_rollback();
    report.problem = "restore not committed: " + st.error().message;
    report.restored_from.clear();
    report.calibrations_restored = 0;
    report.activations_restored = 0;
    return;
  }
  on_commit();
  report.unrestored_sensors.assign(unrestored.begin(), unrestored.end());
  if (!problems.empty()) {
    report.problem =
        std::to_string(problems.size()) + " entries not restored (first: " + problems.front() + ")";
  }
}

SqlResult<std::vector<Calibration>> Writer::Impl::active_calibrations() {
  return db.all_rows(
      std::string("SELECT ") + detail::kCalibrationColumns +
          " FROM sensors s JOIN calibration_activations a ON a.id = (SELECT MAX(id) FROM "
          "calibration_activations WHERE sensor = s.id) JOIN calibrations c ON c.id = "
          "a.calibration ORDER BY s.name",
      std::tuple{}, "active calibrations", detail::decode_calibration_row);
}

}  // namespace plumb::storage
