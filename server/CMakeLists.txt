# server/: the `otolith` executable. DDS (Fast DDS), YAML, and later HTTP live here, at the edge.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(yaml-cpp REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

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
  app/vehicle_feed.cpp)
target_include_directories(otolith_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otolith_server PUBLIC otolith_controllers yaml-cpp Threads::Threads
                      PRIVATE otolith_idl)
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
