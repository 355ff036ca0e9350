# SPDX-License-Identifier: Apache-2.0
# Man pages plumbd(8), plumbctl(1) and plumbsim(1), generated at build time by help2man from
# the programs' --help and --version, with the sections help2man cannot know from
# cmake/man/*.h2m. PLUMB_MAN_PAGES: AUTO (when help2man is installed), ON (required: the
# Debian build), OFF. A cross build runs the programs through CMAKE_CROSSCOMPILING_EMULATOR
# (qemu-user), or has no man pages without one.
set(PLUMB_MAN_PAGES AUTO CACHE STRING "Generate man pages with help2man (AUTO, ON, OFF)")
set_property(CACHE PLUMB_MAN_PAGES PROPERTY STRINGS AUTO ON OFF)
find_program(PLUMB_HELP2MAN help2man)
set(_plumb_man_run "")
if(CMAKE_CROSSCOMPILING)
  if(CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _plumb_man_run)
  else()
    set(_plumb_man_skip "cross build without CMAKE_CROSSCOMPILING_EMULATOR")
  endif()
endif()
if(NOT PLUMB_HELP2MAN)
  set(_plumb_man_skip "help2man not found (Debian package help2man)")
endif()
if(PLUMB_MAN_PAGES STREQUAL "OFF")
  return()
elseif(_plumb_man_skip)
  if(PLUMB_MAN_PAGES STREQUAL "ON")
    message(FATAL_ERROR "PLUMB_MAN_PAGES=ON: ${_plumb_man_skip}")
  endif()
  message(STATUS "man pages: not generated: ${_plumb_man_skip}")
  return()
endif()

# plumb_man_page(TARGET SECTION DESCRIPTION)
function(plumb_man_page target section description)
  set(page ${PROJECT_BINARY_DIR}/man/${target}.${section})
  set(include ${PROJECT_SOURCE_DIR}/cmake/man/${target}.h2m)
  # help2man runs its program argument through the shell: the emulator can precede it.
  set(program "$<TARGET_FILE:${target}>")
  if(_plumb_man_run)
    set(program "${_plumb_man_run} $<TARGET_FILE:${target}>")
  endif()
  add_custom_command(
    OUTPUT ${page}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
    COMMAND ${PLUMB_HELP2MAN} --no-info --no-discard-stderr --section=${section}
            "--name=${description}" --include=${include} "--source=plumb ${PROJECT_VERSION}"
            --output=${page} ${program}
    DEPENDS ${target} ${include}
    COMMENT "help2man: ${target}(${section})"
    VERBATIM)
  add_custom_target(man_${target} ALL DEPENDS ${page})
  install(FILES ${page} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
endfunction()

plumb_man_page(plumbd 8 "tower tilt monitoring daemon")
plumb_man_page(plumbctl 1 "tower tilt monitoring: geodesy, calibration and the plumbd client")
plumb_man_page(plumbsim 1 "a simulated tower of inclinometers on pseudo-terminals")
