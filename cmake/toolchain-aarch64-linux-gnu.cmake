# SPDX-License-Identifier: Apache-2.0
# Cross build for 64-bit ARM gateways (Raspberry Pi CM4, i.MX8): Debian arm64.
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(PLUMB_TRIPLET aarch64-linux-gnu)
set(PLUMB_QEMU qemu-aarch64-static)
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-common.cmake)
