# cyclone_peer: a Cyclone DDS program written only from interfaces.md, the second vendor that proves
# the wire contract. Its C types come from the same IDL through Cyclone's own generator.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cyclone_peer.c)
  return()
endif()
find_program(CYCLONE_IDLC idlc REQUIRED)
set(PEER_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${PEER_GEN_DIR}/otolith.c ${PEER_GEN_DIR}/otolith.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PEER_GEN_DIR}
  COMMAND ${CYCLONE_IDLC} -x final -o ${PEER_GEN_DIR} ${PROJECT_SOURCE_DIR}/idl/otolith.idl
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/otolith.idl
  COMMENT "idlc -x final idl/otolith.idl"
  VERBATIM)
add_executable(cyclone_peer cyclone_peer.c ${PEER_GEN_DIR}/otolith.c)
target_include_directories(cyclone_peer PRIVATE ${PEER_GEN_DIR})
target_link_libraries(cyclone_peer PRIVATE CycloneDDS::ddsc)
target_compile_options(cyclone_peer PRIVATE -Wall -Wextra)
