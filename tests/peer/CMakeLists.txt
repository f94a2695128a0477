# cyclone_peer: a Cyclone DDS program written only from docs/reference/dds.md, the second vendor
# that proves the wire contract. Its C types come from the same IDL through Cyclone's own generator.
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

# cyclone_ros2_peer: ROS 2's message types from idl/ros2/ through Cyclone's idlc (one run per file;
# -x final as rmw_cyclonedds sends ROS messages), publishing sensor_msgs/msg/Imu as a ROS 2 node would.
set(PEER_ROS2_NAMES builtin_interfaces std_msgs geometry_msgs sensor_msgs nav_msgs)
set(PEER_ROS2_SOURCES)
set(PEER_ROS2_IDLS)
foreach(name ${PEER_ROS2_NAMES})
  list(APPEND PEER_ROS2_IDLS ${PROJECT_SOURCE_DIR}/idl/ros2/${name}.idl)
endforeach()
foreach(name ${PEER_ROS2_NAMES})
  add_custom_command(
    OUTPUT ${PEER_GEN_DIR}/ros2/${name}.c ${PEER_GEN_DIR}/ros2/${name}.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PEER_GEN_DIR}/ros2
    COMMAND ${CYCLONE_IDLC} -x final -I ${PROJECT_SOURCE_DIR}/idl/ros2 -o ${PEER_GEN_DIR}/ros2
            ${PROJECT_SOURCE_DIR}/idl/ros2/${name}.idl
    DEPENDS ${PEER_ROS2_IDLS}
    COMMENT "idlc -x final idl/ros2/${name}.idl"
    VERBATIM)
  list(APPEND PEER_ROS2_SOURCES ${PEER_GEN_DIR}/ros2/${name}.c)
endforeach()
add_executable(cyclone_ros2_peer cyclone_ros2_peer.c ${PEER_ROS2_SOURCES})
target_include_directories(cyclone_ros2_peer PRIVATE ${PEER_GEN_DIR}/ros2 ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cyclone_ros2_peer PRIVATE CycloneDDS::ddsc m)
target_compile_options(cyclone_ros2_peer PRIVATE -Wall -Wextra)
