# Installation and the Debian package (docs/guide/installing.md). Included from the top-level
# CMakeLists.txt after the targets exist.
#
#   cmake --install build [--prefix P]     P/bin/otolith, P/etc/otolith/ (or /etc/otolith for /usr),
#                                          P/lib/systemd/system/otolith.service, P/share/doc/otolith
#   cpack -G DEB --config build/CPackConfig.cmake   otolith_<version>_amd64.deb (installs with /usr)
#
# The files under /etc and the unit are placed at install time (cmake/install_system_files.cmake),
# from the prefix really used, so any build tree makes the same package. scripts/test-package.sh
# builds the package and installs it into a clean Debian 12 root.
include(GNUInstallDirs)
include(${PROJECT_SOURCE_DIR}/cmake/otolith_paths.cmake)

set(OTOLITH_PACKAGING_DIR ${CMAKE_BINARY_DIR}/packaging)
# The configuration files installed beside otolith.yaml (conffiles in the package).
set(OTOLITH_CONFIG_FILES ${PROJECT_SOURCE_DIR}/config/dds-loopback.xml
                         ${PROJECT_SOURCE_DIR}/config/dds-same-host-shm.xml
                         ${PROJECT_SOURCE_DIR}/config/dds-rig.xml)

# Build time: the installed otolith.yaml (sessions under the state directory, nothing else changed)
# and the package's copyright file (with the licences of the JavaScript libraries the binary embeds).
set(OTOLITH_NODE_MODULES ${CMAKE_BINARY_DIR}/web/node_modules)
add_custom_command(
  OUTPUT ${OTOLITH_PACKAGING_DIR}/otolith.yaml
  COMMAND ${CMAKE_COMMAND} -DINPUT=${PROJECT_SOURCE_DIR}/config/otolith.yaml
          -DOUTPUT=${OTOLITH_PACKAGING_DIR}/otolith.yaml -P ${PROJECT_SOURCE_DIR}/cmake/packaged_config.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/config/otolith.yaml ${PROJECT_SOURCE_DIR}/cmake/packaged_config.cmake
  COMMENT "packaging/otolith.yaml (sessions_dir under /var/lib/otolith)"
  VERBATIM)
add_custom_command(
  OUTPUT ${OTOLITH_PACKAGING_DIR}/copyright
  COMMAND ${CMAKE_COMMAND} -DTEMPLATE=${PROJECT_SOURCE_DIR}/cmake/debian/copyright.in
          -DOUTPUT=${OTOLITH_PACKAGING_DIR}/copyright
          "-DLICENSES=uPlot|${OTOLITH_NODE_MODULES}/uplot/LICENSE|three.js|${OTOLITH_NODE_MODULES}/three/LICENSE"
          -P ${PROJECT_SOURCE_DIR}/cmake/debian_copyright.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/cmake/debian/copyright.in ${PROJECT_SOURCE_DIR}/cmake/debian_copyright.cmake
          ${PROJECT_SOURCE_DIR}/web/package-lock.json
  COMMENT "packaging/copyright"
  VERBATIM)
add_custom_target(otolith_packaging_files ALL
  DEPENDS ${OTOLITH_PACKAGING_DIR}/otolith.yaml ${OTOLITH_PACKAGING_DIR}/copyright)
add_dependencies(otolith_packaging_files otolith)  # npm ci (the licences) runs for the binary's assets

# Configure time: the unit as this build tree's prefix would install it, for the static tests
# (tests/packaging/); the installed one is rendered from the same template at install time.
otolith_paths("${CMAKE_INSTALL_PREFIX}" OTOLITH_CONFDIR _unitdir OTOLITH_BINDIR OTOLITH_DOCDIR)
configure_file(${PROJECT_SOURCE_DIR}/config/otolith.service.in ${CMAKE_BINARY_DIR}/otolith.service @ONLY)

install(TARGETS otolith RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/guide/installing.md
              ${OTOLITH_PACKAGING_DIR}/copyright
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(CODE "set(OTOLITH_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
set(OTOLITH_BINARY_DIR \"${CMAKE_BINARY_DIR}\")
set(OTOLITH_CONFIG_FILES \"${OTOLITH_CONFIG_FILES}\")")
install(SCRIPT ${PROJECT_SOURCE_DIR}/cmake/install_system_files.cmake)

# The Debian package. Variables: CMake's cpack_gen/deb documentation (CMake 3.25, Debian 12).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME otolith)
set(CPACK_PACKAGE_CONTACT "Otolith maintainers <otolith@invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "motion-cueing server for driving simulators")
# The synopsis is CPACK_PACKAGE_DESCRIPTION_SUMMARY, put first by CPack; this is the long text.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "Otolith reads a simulated car's motion over DDS (or ROS 2, or a game's UDP telemetry),\n"
    "runs a motion-cueing algorithm (classical, adaptive, optimal, nonlinear washout or MPC) at the\n"
    "platform rate and publishes commands for a six-degree-of-freedom Stewart platform over DDS,\n"
    "with a web dashboard and recorded sessions.\n"
    " .\n"
    "The package installs the otolith.service systemd unit but neither enables nor starts it.")
string(REPLACE ";" "" CPACK_DEBIAN_PACKAGE_DESCRIPTION "${CPACK_DEBIAN_PACKAGE_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)           # otolith_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)            # Depends: from dpkg-shlibdeps on the binary
# Depends: dpkg-shlibdeps on the binary, and adduser (postinst) and procps (/bin/kill, the unit's ExecReload).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, procps")
set(CPACK_STRIP_FILES ON)
set(CPACK_OUTPUT_FILE_PREFIX ${OTOLITH_PACKAGING_DIR})
# conffiles: every file under /etc/otolith. Maintainer scripts: the system user, the ownership of
# /etc/otolith, daemon-reload; never enable or start (cmake/debian/postinst).
otolith_paths(/usr _package_confdir _u _b _d)
set(_conffiles "${_package_confdir}/otolith.yaml\n")
foreach(f ${OTOLITH_CONFIG_FILES})
  get_filename_component(name ${f} NAME)
  string(APPEND _conffiles "${_package_confdir}/${name}\n")
endforeach()
file(WRITE ${OTOLITH_PACKAGING_DIR}/control/conffiles "${_conffiles}")
foreach(script postinst prerm postrm)
  file(COPY ${PROJECT_SOURCE_DIR}/cmake/debian/${script} DESTINATION ${OTOLITH_PACKAGING_DIR}/control
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${OTOLITH_PACKAGING_DIR}/control/conffiles
    ${OTOLITH_PACKAGING_DIR}/control/postinst ${OTOLITH_PACKAGING_DIR}/control/prerm
    ${OTOLITH_PACKAGING_DIR}/control/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
