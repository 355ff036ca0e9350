# SPDX-License-Identifier: Apache-2.0
# Shared by cmake/toolchain-*.cmake: a Debian multiarch cross build. PLUMB_TRIPLET and
# PLUMB_QEMU are set by the including file. The compilers come from crossbuild-essential-*,
# the libraries from the multiarch -dev packages (`dpkg --add-architecture`, scripts/cross),
# found in /usr/lib/${PLUMB_TRIPLET} through CMAKE_LIBRARY_ARCHITECTURE; programs (help2man,
# git) are the build machine's. Test programs and help2man run under qemu-user with the
# target's libraries (-L /: the loader of the multiarch libc6:ARCH, which matches its
# libc.so.6; the cross toolchain's /usr/TRIPLET/lib loader is another glibc build, and
# threads crash with it: docs/cross.md §4; binfmt not needed).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${PLUMB_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${PLUMB_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${PLUMB_TRIPLET})
set(CMAKE_FIND_ROOT_PATH /usr/${PLUMB_TRIPLET})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# pkgconf's cross wrapper reads the target's .pc files only.
find_program(PKG_CONFIG_EXECUTABLE NAMES ${PLUMB_TRIPLET}-pkg-config pkg-config)
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/${PLUMB_TRIPLET}/pkgconfig:/usr/share/pkgconfig)
# Extra .pc directories searched first: scripts/cross passes scripts/cross-plplot's (PLplot's
# -dev package cannot be installed for the target beside the build machine's).
set(PLUMB_CROSS_PKG_CONFIG_PATH "" CACHE PATH "Extra pkg-config directories of the target")
if(PLUMB_CROSS_PKG_CONFIG_PATH)
  set(ENV{PKG_CONFIG_PATH} ${PLUMB_CROSS_PKG_CONFIG_PATH})
endif()
find_program(PLUMB_QEMU_PATH ${PLUMB_QEMU})
if(PLUMB_QEMU_PATH)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${PLUMB_QEMU_PATH} -L /)
endif()
