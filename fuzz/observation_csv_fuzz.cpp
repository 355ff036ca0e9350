// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the observation CSV parser (model/include/plumb/model/field_session.hpp,
// docs/calibration.md §7), which plumbd runs on files sent over its socket, and format
// auto-detection.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "plumb/model/field_session.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)plumb::model::parse_observation_csv(text, "fuzz.csv");
  (void)plumb::model::parse_observation_file(text, "fuzz",
                                             plumb::model::ObservationFormat::auto_detect);
  return 0;
}
