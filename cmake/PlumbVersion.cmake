# SPDX-License-Identifier: Apache-2.0
# The version, in one place: project(VERSION) in the top-level CMakeLists.txt, plus where the
# sources came from. At configure time:
#   PLUMB_GIT_COMMIT    the commit (12 hex digits), "unknown" without git
#   PLUMB_VERSION_FULL  PROJECT_VERSION on its release tag v<PROJECT_VERSION>; otherwise
#                       PROJECT_VERSION+<commits since that tag, or since the root>.g<commit>,
#                       with ".dirty" if tracked files differ from HEAD. That sorts after the
#                       release and rises with every commit, as a Debian version must.
# A source tree without git (a release tarball, the copy scripts/package builds) carries the
# two values in .plumb-version at the top of the tree (two lines: full version, commit); with
# neither, PLUMB_VERSION_FULL is PROJECT_VERSION and the commit "unknown".
# Generates ${PROJECT_BINARY_DIR}/generated/plumb/version.hpp (target plumb::version) and
# ${PROJECT_BINARY_DIR}/plumb-version.txt (the full version, for debian/rules).
# Script mode writes that .plumb-version for a copy of the tree (scripts/package):
#   cmake -DPLUMB_VERSION_FILE=OUT -P cmake/PlumbVersion.cmake
if(CMAKE_SCRIPT_MODE_FILE)
  get_filename_component(PROJECT_SOURCE_DIR ${CMAKE_CURRENT_LIST_DIR} DIRECTORY)
  file(STRINGS ${PROJECT_SOURCE_DIR}/CMakeLists.txt _project REGEX "^project\\(plumb VERSION ")
  string(REGEX REPLACE "^project\\(plumb VERSION ([0-9.]+).*" "\\1" PROJECT_VERSION "${_project}")
endif()
set(PLUMB_GIT_COMMIT unknown)
set(PLUMB_VERSION_FULL ${PROJECT_VERSION})
set(_plumb_version_file ${PROJECT_SOURCE_DIR}/.plumb-version)
find_package(Git QUIET)
set(_plumb_git_ok FALSE)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _commit
                  RESULT_VARIABLE _rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(_rc EQUAL 0 AND _commit)
    set(_plumb_git_ok TRUE)
    set(PLUMB_GIT_COMMIT ${_commit})
    execute_process(COMMAND ${GIT_EXECUTABLE} describe --tags --match "v${PROJECT_VERSION}"
                            --long --abbrev=12
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _describe
                    RESULT_VARIABLE _rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_rc EQUAL 0 AND _describe MATCHES "-([0-9]+)-g[0-9a-f]+$")
      set(_count ${CMAKE_MATCH_1})
    else()
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-list --count HEAD
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _count
                      OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    endif()
    execute_process(COMMAND ${GIT_EXECUTABLE} update-index -q --refresh
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_QUIET ERROR_QUIET)
    execute_process(COMMAND ${GIT_EXECUTABLE} diff-index --quiet HEAD --
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE _dirty ERROR_QUIET)
    if(_count STREQUAL "0")
      set(PLUMB_VERSION_FULL ${PROJECT_VERSION})
    elseif(NOT _count MATCHES "^[0-9]+$")
      set(PLUMB_VERSION_FULL "${PROJECT_VERSION}+g${PLUMB_GIT_COMMIT}")
    else()
      set(PLUMB_VERSION_FULL "${PROJECT_VERSION}+${_count}.g${PLUMB_GIT_COMMIT}")
    endif()
    if(NOT _dirty EQUAL 0)
      string(APPEND PLUMB_VERSION_FULL ".dirty")
    endif()
    # A new commit or checkout moves HEAD's reflog: configure again so the version follows.
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --absolute-git-dir
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _gitdir
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_gitdir AND EXISTS ${_gitdir}/logs/HEAD AND NOT CMAKE_SCRIPT_MODE_FILE)
      set_property(DIRECTORY ${PROJECT_SOURCE_DIR} APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                   ${_gitdir}/logs/HEAD)
    endif()
  endif()
endif()
if(NOT _plumb_git_ok AND EXISTS ${_plumb_version_file})
  file(STRINGS ${_plumb_version_file} _lines LIMIT_COUNT 2)
  list(LENGTH _lines _n)
  if(_n EQUAL 2)
    list(GET _lines 0 PLUMB_VERSION_FULL)
    list(GET _lines 1 PLUMB_GIT_COMMIT)
  endif()
  if(NOT CMAKE_SCRIPT_MODE_FILE)
    set_property(DIRECTORY ${PROJECT_SOURCE_DIR} APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                 ${_plumb_version_file})
  endif()
endif()
if(NOT PLUMB_VERSION_FULL MATCHES "^${PROJECT_VERSION}([+].*)?$")
  message(FATAL_ERROR "version ${PLUMB_VERSION_FULL} does not start with ${PROJECT_VERSION}")
endif()
if(CMAKE_SCRIPT_MODE_FILE)
  file(WRITE ${PLUMB_VERSION_FILE} "${PLUMB_VERSION_FULL}\n${PLUMB_GIT_COMMIT}\n")
  return()
endif()
message(STATUS "plumb version ${PLUMB_VERSION_FULL} (commit ${PLUMB_GIT_COMMIT})")

configure_file(${CMAKE_CURRENT_LIST_DIR}/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/plumb/version.hpp @ONLY)
file(WRITE ${PROJECT_BINARY_DIR}/plumb-version.txt "${PLUMB_VERSION_FULL}\n")
add_library(plumb_version INTERFACE)
add_library(plumb::version ALIAS plumb_version)
target_include_directories(plumb_version INTERFACE ${PROJECT_BINARY_DIR}/generated)
