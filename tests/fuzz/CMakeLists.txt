# libFuzzer targets (clang only, -DOTOLITH_FUZZ=ON, in a build directory of their own: the whole
# tree is then compiled with -fsanitize=fuzzer-no-link,address,undefined, see the top CMakeLists).
#   build-fuzz/otolith_fuzz_motion_csv tests/fuzz/corpus/motion_csv
foreach(target motion_csv config http_api game_telemetry)
  add_executable(otolith_fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(otolith_fuzz_${target} PRIVATE otolith_server otolith_controllers)
  target_link_options(otolith_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(otolith_fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endforeach()
add_custom_target(otolith_fuzzers DEPENDS otolith_fuzz_motion_csv otolith_fuzz_config otolith_fuzz_http_api
  otolith_fuzz_game_telemetry)
