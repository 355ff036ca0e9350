# SPDX-License-Identifier: Apache-2.0
# plumb: tower-tilt monitoring daemon, its CLI, simulator, tests and benchmarks.
cmake_minimum_required(VERSION 3.25)
project(plumb VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(PLUMB_WERROR "Treat compiler warnings as errors" OFF)
option(PLUMB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PLUMB_BUILD_TESTS "Build the test suite" ON)
option(PLUMB_BUILD_BENCH "Build the benchmarks" ON)
option(PLUMB_FUZZ "Build libFuzzer targets (needs clang)" OFF)

include(GNUInstallDirs)
include(cmake/PlumbOptions.cmake)
# project(VERSION) above is the one version; PlumbVersion adds the git suffix (plumb::version).
include(cmake/PlumbVersion.cmake)

# Every dependency is a Debian 12 package (scripts/install-deps); nothing is fetched.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)

# Library folders, lowest first. Nothing below daemon/ includes from it.
foreach(dir core model alarms drivers storage protocol poller config uplink sim daemon plot cli
            systemd)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The version header (cmake/PlumbVersion.cmake) for the three programs' --version and the
# daemon's status reply; linked here so that the folders' own CMakeLists stay as they are.
target_link_libraries(plumb_daemon PRIVATE plumb::version)
foreach(program plumbd plumbctl plumbsim)
  target_link_libraries(${program} PRIVATE plumb::version)
endforeach()

# Documentation (Debian: /usr/share/doc/plumb): the README, and the pages it links to as
# docs/*.md beside it so that its links hold; the annotated configuration example.
install(FILES README.md config/plumbd.example.toml DESTINATION ${CMAKE_INSTALL_DOCDIR})
file(GLOB PLUMB_DOC_PAGES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/docs/*.md)
install(FILES ${PLUMB_DOC_PAGES} DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
# The simulator's scenarios and README (Debian package plumb-sim).
install(DIRECTORY sim/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb-sim/scenarios)
install(FILES sim/README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/plumb-sim)
include(cmake/PlumbManPages.cmake)

if(PLUMB_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(PLUMB_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(PLUMB_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
