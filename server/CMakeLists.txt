# server/: the `otolith` executable. DDS (Fast DDS), YAML, and later HTTP live here, at the edge.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)  # `otolith tune` (libnlopt-cxx-dev)

# idl/otolith.idl -> C++ types at build time; generated code is never committed.
set(OTOLITH_IDL ${PROJECT_SOURCE_DIR}/idl/otolith.idl)
set(OTOLITH_GEN_DIR ${CMAKE_BINARY_DIR}/generated)
set(OTOLITH_GEN_SOURCES ${OTOLITH_GEN_DIR}/otolith.cxx ${OTOLITH_GEN_DIR}/otolithPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${OTOLITH_GEN_SOURCES} ${OTOLITH_GEN_DIR}/otolith.h ${OTOLITH_GEN_DIR}/otolithPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${OTOLITH_GEN_DIR}
  COMMAND ${FASTDDSGEN} -replace -d ${OTOLITH_GEN_DIR} ${OTOLITH_IDL}
  DEPENDS ${OTOLITH_IDL}
  COMMENT "fastddsgen idl/otolith.idl"
  VERBATIM)
add_library(otolith_idl STATIC ${OTOLITH_GEN_SOURCES})
target_include_directories(otolith_idl PUBLIC ${OTOLITH_GEN_DIR})
target_link_libraries(otolith_idl PUBLIC fastrtps fastcdr)
set_target_properties(otolith_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(otolith_server STATIC
  config/server_config.cpp
  dds/dds_bridge.cpp
  dds/wire_participant.cpp
  app/command_line.cpp
  app/cueing_server.cpp
  app/config_reload.cpp
  app/input_gate.cpp
  app/session_mcap.cpp
  app/session_recorder.cpp
  app/vehicle_feed.cpp
  bridge/bridge_command.cpp
  bridge/game_telemetry.cpp
  eval/eval_command.cpp
  eval/eval_inputs.cpp
  eval/eval_output.cpp
  http/api.cpp
  mcap/crc32.cpp
  mcap/mcap_reader.cpp
  mcap/mcap_writer.cpp
  http/http_server.cpp
  tune/tune_command.cpp
  tune/tune_objective.cpp
  tune/tune_optimizer.cpp
  tune/tune_parameters.cpp
  tune/tune_report.cpp)
target_include_directories(otolith_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otolith_server PUBLIC otolith_controllers otolith_oracle yaml-cpp nlohmann_json::nlohmann_json Boost::boost
                      PkgConfig::SYSTEMD Threads::Threads
                      PRIVATE otolith_idl PkgConfig::NLOPT)
target_compile_options(otolith_server PRIVATE ${OTOLITH_WARNINGS})

add_executable(otolith app/main.cpp)
target_link_libraries(otolith PRIVATE otolith_server)
target_compile_options(otolith PRIVATE ${OTOLITH_WARNINGS})
target_compile_definitions(otolith PRIVATE
  OTOLITH_SOURCE_CONFIG="${PROJECT_SOURCE_DIR}/config/otolith.yaml")
set_target_properties(otolith PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

include(GNUInstallDirs)
install(TARGETS otolith RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/config/otolith.yaml ${PROJECT_SOURCE_DIR}/config/dds-loopback.xml
        DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/otolith)
# systemd unit: Type=notify with the watchdog; `systemctl enable --now otolith` (README).
configure_file(${PROJECT_SOURCE_DIR}/config/otolith.service.in ${CMAKE_BINARY_DIR}/otolith.service @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/otolith.service DESTINATION lib/systemd/system)

# The web front end's npm packages (uPlot; playwright-core for the browser tests), installed from
# the npm registry with the committed lock file into the build tree.
find_program(NPM npm REQUIRED)
set(OTOLITH_WEB_BUILD ${CMAKE_BINARY_DIR}/web)
set(OTOLITH_UPLOT_JS ${OTOLITH_WEB_BUILD}/node_modules/uplot/dist/uPlot.iife.min.js)
set(OTOLITH_UPLOT_CSS ${OTOLITH_WEB_BUILD}/node_modules/uplot/dist/uPlot.min.css)
# three.js 0.187 is ES modules only: three.module.js imports ./three.core.js; both are served.
set(OTOLITH_THREE_MODULE ${OTOLITH_WEB_BUILD}/node_modules/three/build/three.module.js)
set(OTOLITH_THREE_CORE ${OTOLITH_WEB_BUILD}/node_modules/three/build/three.core.js)
add_custom_command(
  OUTPUT ${OTOLITH_UPLOT_JS} ${OTOLITH_UPLOT_CSS} ${OTOLITH_THREE_MODULE} ${OTOLITH_THREE_CORE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${OTOLITH_WEB_BUILD}
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/web/package.json
          ${PROJECT_SOURCE_DIR}/web/package-lock.json ${OTOLITH_WEB_BUILD}
  COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
  WORKING_DIRECTORY ${OTOLITH_WEB_BUILD}
  DEPENDS ${PROJECT_SOURCE_DIR}/web/package.json ${PROJECT_SOURCE_DIR}/web/package-lock.json
  COMMENT "npm ci (web/)"
  VERBATIM)
set(OTOLITH_REPORT_ASSETS ${CMAKE_BINARY_DIR}/generated/report_assets.cpp)
add_custom_command(
  OUTPUT ${OTOLITH_REPORT_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${OTOLITH_REPORT_ASSETS}
          "-DNAMES=kReportTemplate|kUplotJs|kUplotCss"
          "-DFILES=${PROJECT_SOURCE_DIR}/web/report/report.html|${OTOLITH_UPLOT_JS}|${OTOLITH_UPLOT_CSS}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/web/report/report.html ${OTOLITH_UPLOT_JS} ${OTOLITH_UPLOT_CSS}
          ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "embedding the report template and uPlot"
  VERBATIM)
target_sources(otolith_server PRIVATE ${OTOLITH_REPORT_ASSETS})

# The dashboard (web/dashboard/), embedded like the report, served from GET /.
set(OTOLITH_DASHBOARD_ASSETS ${CMAKE_BINARY_DIR}/generated/dashboard_assets.cpp)
set(OTOLITH_DASHBOARD_FILES ${PROJECT_SOURCE_DIR}/web/dashboard/index.html
    ${PROJECT_SOURCE_DIR}/web/dashboard/app.js ${PROJECT_SOURCE_DIR}/web/dashboard/style.css
    ${PROJECT_SOURCE_DIR}/web/dashboard/view3d.js)
add_custom_command(
  OUTPUT ${OTOLITH_DASHBOARD_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${OTOLITH_DASHBOARD_ASSETS}
          "-DNAMES=kDashboardHtml|kDashboardJs|kDashboardCss|kDashboardView3dJs"
          "-DFILES=${PROJECT_SOURCE_DIR}/web/dashboard/index.html|${PROJECT_SOURCE_DIR}/web/dashboard/app.js|${PROJECT_SOURCE_DIR}/web/dashboard/style.css|${PROJECT_SOURCE_DIR}/web/dashboard/view3d.js"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${OTOLITH_DASHBOARD_FILES} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "embedding the dashboard"
  VERBATIM)
target_sources(otolith_server PRIVATE ${OTOLITH_DASHBOARD_ASSETS})
# three.js for the dashboard's 3-D view, in a source of its own (2 MB: rebuilt only when it changes).
set(OTOLITH_THREE_ASSETS ${CMAKE_BINARY_DIR}/generated/three_assets.cpp)
add_custom_command(
  OUTPUT ${OTOLITH_THREE_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${OTOLITH_THREE_ASSETS}
          "-DNAMES=kThreeModuleJs|kThreeCoreJs"
          "-DFILES=${OTOLITH_THREE_MODULE}|${OTOLITH_THREE_CORE}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${OTOLITH_THREE_MODULE} ${OTOLITH_THREE_CORE} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "embedding three.js"
  VERBATIM)
target_sources(otolith_server PRIVATE ${OTOLITH_THREE_ASSETS})
