// SPDX-License-Identifier: Apache-2.0
// plumbd's local socket protocol, version 1, as both ends use it (docs/protocol.md):
// - vocabulary.hpp: the version, limits, method names and access, numbered error codes;
// - request.hpp: a request line parsed and validated into a Request;
// - framing.hpp: request, reply and stream lines;
// - calibration_document.hpp: calib.apply's document and the calibration parameter names.
#pragma once

#include "plumb/protocol/calibration_document.hpp"
#include "plumb/protocol/framing.hpp"
#include "plumb/protocol/request.hpp"
#include "plumb/protocol/vocabulary.hpp"
