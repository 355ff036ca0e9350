# SPDX-License-Identifier: Apache-2.0
# Installs plumbd's systemd unit, sysusers.d/tmpfiles.d snippets, the GPIO udev rule and the
# configuration /etc/plumb/plumbd.toml (the annotated example, which is also the embedded
# default). The unit names absolute paths, and `cmake --install --prefix P` may differ from
# the prefix configured: so the unit is configured and the configuration's directory chosen
# at install time (systemd/install.cmake), from the GNUInstallDirs directories and the
# prefix in effect then. PLUMB_*DIR below are relative to that prefix unless absolute; the
# Debian build sets them absolute (/lib/systemd/system, /lib/udev/rules.d: debian/rules).
set(PLUMB_SYSTEMDUNITDIR lib/systemd/system CACHE STRING "systemd system unit directory")
set(PLUMB_SYSUSERSDIR lib/sysusers.d CACHE STRING "sysusers.d directory")
set(PLUMB_TMPFILESDIR lib/tmpfiles.d CACHE STRING "tmpfiles.d directory")
set(PLUMB_UDEVRULESDIR lib/udev/rules.d CACHE STRING "udev rules directory")

install(FILES plumb.sysusers.conf DESTINATION ${PLUMB_SYSUSERSDIR} RENAME plumb.conf)
install(FILES plumb.tmpfiles.conf DESTINATION ${PLUMB_TMPFILESDIR} RENAME plumb.conf)
install(FILES 60-plumb-gpio.rules DESTINATION ${PLUMB_UDEVRULESDIR})
install(CODE "
  set(PLUMB_SOURCE_DIR [[${PROJECT_SOURCE_DIR}]])
  set(PLUMB_STAGE_DIR [[${CMAKE_CURRENT_BINARY_DIR}/install-time]])
  set(PLUMB_BINDIR [[${CMAKE_INSTALL_BINDIR}]])
  set(PLUMB_SYSCONFDIR [[${CMAKE_INSTALL_SYSCONFDIR}]])
  set(PLUMB_DOCDIR [[${CMAKE_INSTALL_DOCDIR}]])
  set(PLUMB_SYSTEMDUNITDIR [[${PLUMB_SYSTEMDUNITDIR}]])
  include([[${CMAKE_CURRENT_SOURCE_DIR}/install.cmake]])
")
# The uplink's example drop-in (docs/uplink.md "Deployment"): documentation, not enabled.
install(FILES plumbd.service.d/uplink.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples/plumbd.service.d)
