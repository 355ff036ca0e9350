// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the Leica GSI-8/16 parser (model/include/plumb/model/gsi.hpp) and the
// observation-file front end over it, which plumbd runs on job files sent over its socket.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "plumb/model/field_session.hpp"
#include "plumb/model/gsi.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto g = plumb::model::parse_gsi(text);
  if (g) (void)plumb::model::observations_of(*g);
  auto f =
      plumb::model::parse_observation_file(text, "fuzz.gsi", plumb::model::ObservationFormat::gsi);
  if (f) (void)plumb::model::to_observations(f->observations);
  return 0;
}
