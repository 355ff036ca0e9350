# SPDX-License-Identifier: Apache-2.0
# Packaging and installation (issue 15): the install prefix decides the paths, one version
# everywhere, and the installed tree runs (the same deployment test scripts/package runs on
# the .deb files).
add_test(NAME package.prefix_install
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/prefix_install_test.sh ${PROJECT_BINARY_DIR})
add_test(NAME package.version
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/version_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${PROJECT_VERSION} $<TARGET_FILE:plumbd>
                 $<TARGET_FILE:plumbctl> $<TARGET_FILE:plumbsim>)
add_test(NAME package.deploy_installed
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.sh --cmake ${PROJECT_BINARY_DIR})
set_tests_properties(package.prefix_install package.version package.deploy_installed
                     PROPERTIES TIMEOUT 120)
add_test(NAME package.spdx_headers
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/spdx_test.sh ${PROJECT_SOURCE_DIR})
