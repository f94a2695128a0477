# Install-time half of cmake/packaging.cmake (install(SCRIPT)): the files whose place depends on the
# prefix the installation really uses (cmake --install --prefix P, or cpack, which installs with
# /usr), not the one the build tree was configured with. With /usr (the package): /etc/otolith and
# /lib/systemd/system (Debian 12's systemdsystemunitdir); with any other prefix P: P/etc/otolith and
# P/lib/systemd/system (systemd reads /usr/local/lib/systemd/system too). Expects OTOLITH_SOURCE_DIR,
# OTOLITH_BINARY_DIR and OTOLITH_CONFIG_FILES (the files beside otolith.yaml).
include("${OTOLITH_SOURCE_DIR}/cmake/otolith_paths.cmake")
otolith_paths("${CMAKE_INSTALL_PREFIX}" confdir unitdir bindir docdir)

# The configuration: otolith.yaml as packaged (packaged_config.cmake) and the DDS profiles. In the
# package they are conffiles (packaging.cmake): an administrator's edits survive upgrades.
file(INSTALL DESTINATION "${confdir}" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${OTOLITH_BINARY_DIR}/packaging/otolith.yaml" ${OTOLITH_CONFIG_FILES})

# The unit, rendered with this installation's paths.
set(OTOLITH_BINDIR "${bindir}")
set(OTOLITH_CONFDIR "${confdir}")
set(OTOLITH_DOCDIR "${docdir}")
configure_file("${OTOLITH_SOURCE_DIR}/config/otolith.service.in"
               "${OTOLITH_BINARY_DIR}/packaging/install/otolith.service" @ONLY)
file(INSTALL DESTINATION "${unitdir}" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${OTOLITH_BINARY_DIR}/packaging/install/otolith.service")

# The changelog, once the repository has one (checked at install time, so adding it needs no
# reconfiguration).
if(EXISTS "${OTOLITH_SOURCE_DIR}/CHANGELOG.md")
  file(INSTALL DESTINATION "${docdir}" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
       FILES "${OTOLITH_SOURCE_DIR}/CHANGELOG.md")
endif()
