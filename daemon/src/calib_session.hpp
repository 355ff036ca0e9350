// SPDX-License-Identifier: Apache-2.0
// Worker side of the field calibration methods (docs/protocol.md "Calibration sessions"):
// calib.session.start|mark|stop|add|show|list, calib.solve, calib.apply with sessions and
// calib.reprocess.status. Private to plumb::daemon; runs on a worker lane with that lane's
// read connection, and reaches the storage writer only through Runtime::with_writer.
#pragma once

#include <atomic>
#include <string>

#include "request_handler.hpp"

namespace plumb::daemon {

class Runtime;

// The answer of one field calibration request (nullopt: not one of those methods).
std::optional<std::string> answer_calib_session(SlowRequest& q, storage::Reader* reader,
                                                Runtime& runtime,
                                                const std::atomic<bool>& stopping);

// After a calib.apply (sessions or document) stored and activated the calibration
// (q.calibration, `reply` the ok reply): with reprocess_from_utc_ns, queues the background
// re-correction of the sensor's stored samples from that time to the calibration's
// applied_utc_ns, and adds the job to the reply as `reprocess`. Without it, or when `reply`
// is an error, returns `reply` unchanged.
std::string queue_reprocess(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                            const std::atomic<bool>& stopping, std::string reply);

}  // namespace plumb::daemon
