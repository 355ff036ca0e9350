// SPDX-License-Identifier: Apache-2.0
// Internal to the field calibration methods: the reply helpers shared by the session side
// (calib_session.cpp) and the model side (calib_solve.cpp: add, solve, apply with sessions).
#pragma once

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <future>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "calib_session.hpp"
#include "plumb/model/field_session.hpp"
#include "plumb/storage/reader.hpp"
#include "reply_json.hpp"
#include "writer_wait.hpp"

namespace plumb::daemon::calib_detail {

using namespace reply;

inline std::string timeout(const SlowRequest& q) {
  return err(q.request, ErrorCode::storage_timeout,
             fmt::format("storage did not answer within {:g} s (disk stalled?); the change is "
                         "made when it does (check calib session show)",
                         std::chrono::duration<double>(q.storage_wait).count()));
}

// A refused solve step: the error code and message of the reply.
struct Refusal {
  ErrorCode code = ErrorCode::internal;
  std::string message;
};

// Writer refusals of session steps are session_rejected; anything else is a storage error.
std::string writer_error(const protocol::Request& r, const storage::SqlError& e);
// A session file as JSON (`length`: its content's bytes).
json file_json(const storage::SessionFile& f, std::size_t length);
json gates_json(const std::vector<model::GateFailure>& gates);

// The model side (calib_solve.cpp).
std::string session_add(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                        const std::atomic<bool>& stopping);
std::string solve(const SlowRequest& q, storage::Reader* rd);
std::string apply_sessions(SlowRequest& q, storage::Reader* rd, Runtime& runtime,
                           const std::atomic<bool>& stopping);

}  // namespace plumb::daemon::calib_detail
