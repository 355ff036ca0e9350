# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::storage: round trips, rollups, migration, crash, power cut, faults.
add_executable(plumb_storage_crash_child crash_child.cpp)
target_link_libraries(plumb_storage_crash_child PRIVATE plumb::storage spdlog::spdlog plumb::warnings)

add_executable(plumb_storage_make_fixture make_fixture.cpp)
target_link_libraries(plumb_storage_make_fixture PRIVATE plumb::storage spdlog::spdlog plumb::warnings)

plumb_add_gtest(plumb_storage_tests
  SOURCES roundtrip_test.cpp rollup_test.cpp migration_test.cpp crash_test.cpp
          powercut_vfs.cpp powercut_test.cpp fault_test.cpp recovery_test.cpp window_test.cpp latest_test.cpp
          tower_reference_test.cpp rollback_test.cpp
  LIBS plumb::storage plumb::test_support)
add_dependencies(plumb_storage_tests plumb_storage_crash_child)
target_compile_definitions(plumb_storage_tests PRIVATE
  PLUMB_STORAGE_CRASH_CHILD="$<TARGET_FILE:plumb_storage_crash_child>"
  PLUMB_STORAGE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
