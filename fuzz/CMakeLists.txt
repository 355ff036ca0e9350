# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets, one per frame decoder (clang only; scripts/fuzz configures and runs them).
#
# The targets compile the pure codec sources themselves (not all of plumb::drivers with its
# libmodbus/libgpiod buses), so the instrumented build stays small.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PLUMB_FUZZ=ON needs clang: configure with CXX=clang++-14 (see scripts/fuzz)")
endif()
set(PLUMB_FUZZ_CODEC_SOURCES
  modbus_codec.cpp bcd_codec.cpp serial_port.cpp can_frame.cpp can_cia410.cpp can_j1939.cpp
  can_candump.cpp)
list(TRANSFORM PLUMB_FUZZ_CODEC_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/drivers/src/)
add_library(plumb_fuzz_codecs STATIC ${PLUMB_FUZZ_CODEC_SOURCES})
target_include_directories(plumb_fuzz_codecs PUBLIC ${PROJECT_SOURCE_DIR}/drivers/include
                           PRIVATE ${PROJECT_SOURCE_DIR}/drivers/src)
target_link_libraries(plumb_fuzz_codecs PUBLIC plumb::core fmt::fmt)
target_compile_options(plumb_fuzz_codecs PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
set(PLUMB_FUZZ_TARGETS modbus_reply bcd_frame canopen j1939 candump_line)
foreach(t ${PLUMB_FUZZ_TARGETS})
  add_executable(fuzz_${t} ${t}_fuzz.cpp)
  target_link_libraries(fuzz_${t} PRIVATE plumb_fuzz_codecs plumb::warnings)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# The socket protocol's request parser and calibration-document reader (protocol/src: pure
# text in, text out; plumbd parses every request line with it). Only those sources are
# instrumented; they link the uninstrumented plumb::storage for the event-kind names.
file(GLOB PLUMB_FUZZ_PROTOCOL_SOURCES ${PROJECT_SOURCE_DIR}/protocol/src/*.cpp)
add_executable(fuzz_protocol protocol_fuzz.cpp ${PLUMB_FUZZ_PROTOCOL_SOURCES})
target_include_directories(fuzz_protocol PRIVATE ${PROJECT_SOURCE_DIR}/protocol/include
                           ${PROJECT_SOURCE_DIR}/protocol/src)
target_link_libraries(fuzz_protocol PRIVATE plumb::storage plumb::model plumb::core nlohmann_json::nlohmann_json
                      fmt::fmt plumb::warnings)
# -UNDEBUG: nlohmann-json's own assertions (JSON_ASSERT, e.g. operator[] of a missing key on a
# const object, which is undefined behaviour without them) abort under the fuzzer.
target_compile_options(fuzz_protocol PRIVATE -fsanitize=fuzzer,address,undefined -UNDEBUG)
target_link_options(fuzz_protocol PRIVATE -fsanitize=fuzzer,address,undefined)

# The observation-file parsers plumbd runs on technicians' job files sent over the socket
# (issue 11): model/src/gsi*.cpp (blocks, words, block times) and model/src/observation_file.cpp,
# instrumented, with the one helper they call (angle_to_deg in model/src/geometry.cpp); no
# Eigen, not all of plumb::model.
set(PLUMB_FUZZ_OBS_SOURCES gsi.cpp gsi_words.cpp gsi_block_time.cpp observation_file.cpp
    geometry.cpp)
list(TRANSFORM PLUMB_FUZZ_OBS_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/model/src/)
foreach(t gsi observation_csv)
  add_executable(fuzz_${t} ${t}_fuzz.cpp ${PLUMB_FUZZ_OBS_SOURCES})
  target_include_directories(fuzz_${t} PRIVATE ${PROJECT_SOURCE_DIR}/model/include)
  target_link_libraries(fuzz_${t} PRIVATE plumb::core plumb::warnings)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
