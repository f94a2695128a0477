# Installation and the service, checked in the build tree (the whole package in a clean Debian 12
# root: scripts/test-package.sh).
add_test(NAME packaging.unit_exposure
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/unit_exposure.sh ${CMAKE_BINARY_DIR}/otolith.service 2.5)
set_tests_properties(packaging.unit_exposure PROPERTIES LABELS static SKIP_RETURN_CODE 77 TIMEOUT 60)
add_test(NAME packaging.install_layout
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(packaging.install_layout PROPERTIES LABELS static TIMEOUT 120)
