find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: the controllers library and the server's pieces, no network. The tree mirrors the
# source (tests/unit/controllers/mpc/ tests controllers/mpc/); tests/unit/support/ holds helpers.
file(GLOB_RECURSE OTOLITH_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp)
add_executable(otolith_unit_tests ${OTOLITH_UNIT_TESTS} unit/support/allocation_counter.cpp)
target_link_libraries(otolith_unit_tests PRIVATE otolith_server otolith_controllers GTest::gtest_main)
target_compile_definitions(otolith_unit_tests PRIVATE
  OTOLITH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The same executable's whole-drive runs (every built-in drive, or the oracle's whole-drive QP)
# carry the label acceptance instead of unit: `ctest -L unit` is the quick loop, `-L acceptance`
# the slow checks of what the driver feels and the platform does over real drives (the sanitizer
# stage runs -L unit only).
set(OTOLITH_ACCEPTANCE_TESTS
    "*OracleCueing.*:*OracleBodyRateRule.*:*VehicleScenarios.*:*WashoutRotationFalseCues.*:*MpcRotationFalseCues.*:*MpcSpecificForceFalseCues.*:*ReturnsToNeutral.*:ReturnToNeutral.*:*OnScenario.*:*MpcWithSteeringNoise.*")
gtest_discover_tests(otolith_unit_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${OTOLITH_ACCEPTANCE_TESTS}"
                     PROPERTIES LABELS unit)
gtest_discover_tests(otolith_unit_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${OTOLITH_ACCEPTANCE_TESTS}"
                     PROPERTIES LABELS acceptance)

# Static checks on the sources: every citation of a *.md file and every relative link in README.md,
# CHANGELOG.md and docs/ resolves (scripts/check-docs.sh; bash, grep, awk only).
add_test(NAME docs.citations COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-docs.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.citations PROPERTIES LABELS static TIMEOUT 60)
# Every tracked C++ source is formatted by .clang-format (scripts/check-format.sh; clang-format 14).
add_test(NAME format.clang_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(format.clang_format PROPERTIES LABELS static TIMEOUT 120)

# A ROS 2 node's view of the wire without ROS (Fast DDS with ROS 2's type names and QoS).
add_executable(ros2_fastdds_peer peer/ros2_fastdds_peer.cpp)
target_link_libraries(ros2_fastdds_peer PRIVATE otolith_ros2_idl)
target_include_directories(ros2_fastdds_peer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/peer)
target_compile_options(ros2_fastdds_peer PRIVATE ${OTOLITH_WARNINGS})

# Integration tests: `otolith serve` and `otolith sim` as real processes over loopback DDS.
file(GLOB OTOLITH_INTEGRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*_test.cpp)
add_executable(otolith_integration_tests ${OTOLITH_INTEGRATION_TESTS} integration/process.cpp)
target_link_libraries(otolith_integration_tests PRIVATE otolith_server GTest::gtest_main)
target_compile_definitions(otolith_integration_tests PRIVATE
  OTOLITH_BINARY="$<TARGET_FILE:otolith>"
  OTOLITH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  OTOLITH_CYCLONE_PEER="$<$<TARGET_EXISTS:cyclone_peer>:$<TARGET_FILE:cyclone_peer>>"
  OTOLITH_CYCLONE_ROS2_PEER="$<$<TARGET_EXISTS:cyclone_ros2_peer>:$<TARGET_FILE:cyclone_ros2_peer>>"
  OTOLITH_ROS2_FASTDDS_PEER="$<TARGET_FILE:ros2_fastdds_peer>")
add_dependencies(otolith_integration_tests otolith ros2_fastdds_peer)
gtest_discover_tests(otolith_integration_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration TIMEOUT 120)

# The second DDS vendor: a Cyclone DDS peer written only from docs/reference/dds.md.
find_package(CycloneDDS QUIET)
if(CycloneDDS_FOUND)
  add_subdirectory(peer)
endif()

if(OTOLITH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The systemd unit's hardening and the install layout of the package (cmake/packaging.cmake).
add_subdirectory(packaging)

# A real browser (Debian's Chromium, driven by playwright-core from the npm registry) against the
# real server and its dashboard. Skips itself when Chromium is not installed.
# One ctest per file (each runs its own server on its own domain and port), so that none grows
# beyond ~2 minutes on 2 cores. OTOLITH_SCREENSHOTS=web/screenshots in the environment writes the
# screenshots kept in web/screenshots/ there instead of into test-artifacts.
find_program(NODE node)
if(NODE)
  foreach(name dashboard dashboard_state dashboard_study dashboard_platform dashboard_config dashboard_compare dashboard_fault dashboard_falsecue dashboard_drive dashboard_takeover report)
    add_test(NAME browser.${name}
             COMMAND ${NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/browser/${name}.test.mjs)
    set_tests_properties(browser.${name} PROPERTIES LABELS browser TIMEOUT 300
      ENVIRONMENT "OTOLITH_BINARY=$<TARGET_FILE:otolith>;OTOLITH_WEB_MODULES=${CMAKE_BINARY_DIR}/web/node_modules;OTOLITH_SOURCE_DIR=${PROJECT_SOURCE_DIR};OTOLITH_ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts")
  endforeach()
endif()

# Otolith's MCAP files (eval --mcap-out, a serve --demo session over HTTP) read back by an
# independent reader, @mcap/core from npm (installed into build/web/node_modules).
if(NODE)
  add_test(NAME mcap.reader
           COMMAND ${NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/mcap/mcap_core.test.mjs)
  set_tests_properties(mcap.reader PROPERTIES LABELS integration TIMEOUT 180
    ENVIRONMENT "OTOLITH_BINARY=$<TARGET_FILE:otolith>;OTOLITH_WEB_MODULES=${CMAKE_BINARY_DIR}/web/node_modules;OTOLITH_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()

# Static checks of the tree itself (no build products): the include graph's rooms.
add_test(NAME static.layers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh)
set_tests_properties(static.layers PROPERTIES LABELS static TIMEOUT 60)
