// SPDX-License-Identifier: Apache-2.0
// The "export" method: a sensor's stored samples, raw and corrected, one page per request
// with a cursor (docs/protocol.md "Export"). Private to plumb::daemon.
#pragma once

#include <string>

#include "plumb/protocol/protocol.hpp"
#include "plumb/storage/reader.hpp"

namespace plumb::daemon {

// The reply line for one page: at most request.limit samples with utc_ns in
// [max(from, after + 1), to), oldest first, and the cursor of the next page (null: done).
// The daemon holds one page at a time, however long the span.
std::string export_page(const protocol::Request& request, storage::Reader* reader);

}  // namespace plumb::daemon
