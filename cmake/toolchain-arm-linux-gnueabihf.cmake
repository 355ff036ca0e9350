# SPDX-License-Identifier: Apache-2.0
# Cross build for 32-bit ARM gateways (i.MX6, Allwinner, 32-bit Raspberry Pi OS): Debian
# armhf. 64-bit time_t and off_t (glibc's _TIME_BITS=64, which needs _FILE_OFFSET_BITS=64):
# a gateway runs past 2038, and this build is where 32-bit time_t and long bugs show.
#   cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-arm-linux-gnueabihf.cmake
set(CMAKE_SYSTEM_PROCESSOR arm)
set(PLUMB_TRIPLET arm-linux-gnueabihf)
set(PLUMB_QEMU qemu-arm-static)
set(CMAKE_C_FLAGS_INIT "-D_TIME_BITS=64 -D_FILE_OFFSET_BITS=64")
set(CMAKE_CXX_FLAGS_INIT "-D_TIME_BITS=64 -D_FILE_OFFSET_BITS=64")
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-common.cmake)
