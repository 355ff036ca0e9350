# SPDX-License-Identifier: Apache-2.0
# plumbctl: the technician's command-line tool (offline commands and the daemon client).
# Each command group lives in its own *_cmd.cpp and registers itself in main.cpp (the daemon
# groups through daemon_cmd.cpp); every other .cpp here is support code in
# plumb_cli_support, which the tests link too. A command group too big for one file keeps
# its parts in a folder of its name (geodesy/, calib/).
file(GLOB PLUMBCTL_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_cmd.cpp)
file(GLOB PLUMBCTL_GROUP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/geodesy/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/calib/*.cpp)
file(GLOB PLUMBCTL_ALL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(PLUMBCTL_SUPPORT_SOURCES ${PLUMBCTL_ALL_SOURCES})
list(REMOVE_ITEM PLUMBCTL_SUPPORT_SOURCES ${PLUMBCTL_CMD_SOURCES}
     ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)

add_library(plumb_cli_support STATIC ${PLUMBCTL_SUPPORT_SOURCES})
add_library(plumb::cli_support ALIAS plumb_cli_support)
target_include_directories(plumb_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# plumb::protocol: the socket protocol's vocabulary and framing, shared with plumbd.
target_link_libraries(plumb_cli_support PUBLIC plumb::core plumb::protocol
                      nlohmann_json::nlohmann_json PRIVATE fmt::fmt CLI11::CLI11 plumb::warnings)

add_executable(plumbctl main.cpp ${PLUMBCTL_CMD_SOURCES} ${PLUMBCTL_GROUP_SOURCES})
target_link_libraries(plumbctl PRIVATE plumb::cli_support plumb::protocol plumb::core plumb::model
                      CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog plumb::plot plumb::warnings)
foreach(lib drivers storage config daemon)
  if(TARGET plumb::${lib})
    target_link_libraries(plumbctl PRIVATE plumb::${lib})
  endif()
endforeach()
install(TARGETS plumbctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
