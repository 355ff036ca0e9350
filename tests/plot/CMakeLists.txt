# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::plot (data model, text chart, PLplot files) and of `plumbctl plot` against
# the real plumbd and plumbsim. Files are checked with zlib (PNG IDAT) and an XML tag scan.
find_package(ZLIB REQUIRED)
plumb_add_gtest(plumb_plot_tests
                SOURCES figure_test.cpp text_chart_test.cpp text_band_test.cpp plplot_backend_test.cpp
                LIBS plumb::plot plumb::core ZLIB::ZLIB plumb::test_support)

plumb_add_gtest(plumb_plot_cli_tests SOURCES plot_cli_test.cpp
                LIBS plumb::core ZLIB::ZLIB nlohmann_json::nlohmann_json plumb::test_support)
target_compile_definitions(plumb_plot_cli_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>"
                           PLUMB_TABLE1_CSV="${PROJECT_SOURCE_DIR}/examples/calib/table1.csv")
add_dependencies(plumb_plot_cli_tests plumbd plumbsim plumbctl)

# plot calib --session on a real calibration session (plumbsim's rig, plumbd, plumbctl): its
# own executable, a real-time test of about 30 s.
plumb_add_gtest(plumb_plot_calib_session_tests SOURCES plot_calib_session_test.cpp
                LIBS plumb::core ZLIB::ZLIB nlohmann_json::nlohmann_json fmt::fmt plumb::test_support)
target_include_directories(plumb_plot_calib_session_tests PRIVATE
                           ${PROJECT_SOURCE_DIR}/tests/daemon)
target_compile_definitions(plumb_plot_calib_session_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>"
                           PLUMB_CALIB14_JSON="${PROJECT_SOURCE_DIR}/sim/scenarios/calib14.json")
add_dependencies(plumb_plot_calib_session_tests plumbd plumbsim plumbctl)
