// SPDX-License-Identifier: Apache-2.0
// Loads and validates plumbd's TOML configuration (see config.hpp).
#include "plumb/config/config.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "alarm_config.hpp"
#include "plumb/drivers/registry.hpp"
#include "problems.hpp"
#include "readers.hpp"

namespace plumb::config {

using detail::Problems;
using detail::TableReader;

bool is_can_protocol(std::string_view protocol) noexcept {
  return drivers::is_can_protocol(protocol);  // the drivers' one protocol table
}

const Bus* Config::find_bus(std::string_view name) const {
  for (const auto& b : buses) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

const Level* Config::find_level(std::string_view name) const {
  for (const auto& l : levels) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

std::string ConfigProblem::text() const {
  if (key.empty()) return fmt::format("{}:{}: {}", file, line, message);
  return fmt::format("{}:{}: key '{}': {}", file, line, key, message);
}

std::string ConfigError::message() const {
  std::string out;
  for (const auto& p : problems) {
    if (!out.empty()) out += '\n';
    out += p;
  }
  return out;
}

Result<Config, ConfigError> parse(std::string_view toml_text, std::string_view name) {
  Problems problems{std::string(name)};
  toml::table root;
  try {
    root = toml::parse(toml_text, name);
  } catch (const toml::parse_error& e) {
    problems.add(static_cast<int>(e.source().begin.line), "",
                 fmt::format("TOML syntax error: {}", e.description()));
    return unexpected(problems.take());
  }

  Config c;
  c.source = std::string(name);
  TableReader r(root, "", problems);
  detail::read_tower(r, c, problems);
  detail::each_table(r, "level", problems, [&](TableReader& lr, const toml::table&) {
    detail::read_level(lr, c, problems);
  });
  detail::each_table(r, "bus", problems, [&](TableReader& br, const toml::table&) {
    detail::read_bus(br, c, problems);
  });
  detail::each_table(r, "sensor", problems, [&](TableReader& sr, const toml::table&) {
    detail::read_sensor(sr, c, problems);
  });
  detail::read_sections(r, c, problems);
  for (const char* k : detail::kAlarmRootKeys) (void)r.get(k);  // read by alarm_config.cpp
  r.finish();
  std::sort(c.levels.begin(), c.levels.end(),
            [](const Level& a, const Level& b) { return a.height_m < b.height_m; });
  std::vector<detail::AlarmProblem> alarm_problems;
  detail::read_alarm_config(root, c, alarm_problems);
  for (const auto& p : alarm_problems) problems.add(p.line, p.key, p.what);
  // Cross-checks run even after errors of single keys, so one run reports every problem;
  // they skip what a single-key error left empty (config_checks: nothing said twice).
  detail::cross_check(c, problems);
  if (!problems.empty()) return unexpected(problems.take());
  return c;
}

Result<Config, ConfigError> load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const std::string why = std::strerror(errno);
    return unexpected(ConfigError{{fmt::format("{}: cannot open: {}", path, why)},
                                  {ConfigProblem{path, 0, "", "cannot open: " + why}}});
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  return parse(buf.str(), path);
}

}  // namespace plumb::config
