# SPDX-License-Identifier: Apache-2.0
# Runs at install time (systemd/CMakeLists.txt): resolves the install directories against the
# prefix of this install, configures plumbd.service with them and installs it and the
# configuration. CMAKE_INSTALL_PREFIX is the one `cmake --install --prefix` gave, and
# file(INSTALL) prepends DESTDIR and records the files in install_manifest.txt.

# The absolute form of a GNUInstallDirs directory, by the rules of GNUInstallDirs(3)
# "Special Cases": SYSCONFDIR, LOCALSTATEDIR and RUNSTATEDIR are /etc, /var and /var/run for
# the prefixes / and /usr, and /etc/opt/<prefix> etc. for a prefix under /opt.
function(plumb_full_dir out kind dir)
  string(REGEX REPLACE "/+$" "" prefix "${CMAKE_INSTALL_PREFIX}")
  if(IS_ABSOLUTE "${dir}")
    set(full "${dir}")
  elseif(kind STREQUAL "SPECIAL" AND (prefix STREQUAL "" OR prefix STREQUAL "/usr"))
    set(full "/${dir}")
  elseif(kind STREQUAL "SPECIAL" AND prefix MATCHES "^/opt/")
    set(full "/${dir}${prefix}")
  else()
    set(full "${prefix}/${dir}")
  endif()
  set(${out} "${full}" PARENT_SCOPE)
endfunction()

# The names the unit template uses (the values GNUInstallDirs would give at this prefix).
plumb_full_dir(CMAKE_INSTALL_FULL_BINDIR PLAIN "${PLUMB_BINDIR}")
plumb_full_dir(CMAKE_INSTALL_FULL_SYSCONFDIR SPECIAL "${PLUMB_SYSCONFDIR}")
plumb_full_dir(CMAKE_INSTALL_FULL_DOCDIR PLAIN "${PLUMB_DOCDIR}")
plumb_full_dir(unitdir PLAIN "${PLUMB_SYSTEMDUNITDIR}")

configure_file("${PLUMB_SOURCE_DIR}/systemd/plumbd.service.in" "${PLUMB_STAGE_DIR}/plumbd.service"
               @ONLY)
file(INSTALL DESTINATION "${unitdir}" TYPE FILE FILES "${PLUMB_STAGE_DIR}/plumbd.service")
# The configuration the unit names; a Debian conffile (everything under /etc is one).
file(INSTALL DESTINATION "${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb" TYPE FILE
     RENAME plumbd.toml FILES "${PLUMB_SOURCE_DIR}/config/plumbd.example.toml")
