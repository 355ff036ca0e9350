// SPDX-License-Identifier: Apache-2.0
// The configuration's error collector: every problem of one file with its line and key,
// in the order found, each once (config.hpp, ConfigError).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "plumb/config/config.hpp"

namespace plumb::config::detail {

class Problems {
 public:
  explicit Problems(std::string file) : file_(std::move(file)) {}
  // "FILE:LINE: key 'K': what" (no key: "FILE:LINE: what"). A problem already reported at
  // the same line and key with the same text is not added again.
  void add(int line, std::string_view key, std::string_view what);
  [[nodiscard]] bool empty() const { return items_.empty(); }
  // Whether an unknown key of `section` ("sensor[0]") was taken for a misspelt `name`
  // ("did you mean 'address'?"): the value the section meant to give is then unknown.
  [[nodiscard]] bool misspelt(std::string_view section, std::string_view name) const;
  [[nodiscard]] const std::string& file() const { return file_; }
  ConfigError take();

 private:
  std::string file_;
  std::vector<ConfigProblem> items_;
};

// "a string", "an integer", "an array": a TOML value type with its article.
std::string_view toml_type_phrase(std::string_view type_name);

// The key a driver's refusal of a sensor is about (drivers/presets.cpp messages): "address"
// for an address, "options.K" for option K, else "options" when the sensor has options, else
// "driver".
std::string driver_error_key(std::string_view message, bool has_options);

}  // namespace plumb::config::detail
