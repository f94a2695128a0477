# Benchmarks and measuring tools: they report, they never assert
# (docs/guide/development.md#benchmarks-and-measuring-tools).
find_package(benchmark REQUIRED)
add_executable(otolith_bench cueing_bench.cpp)
target_link_libraries(otolith_bench PRIVATE otolith_controllers benchmark::benchmark)

add_executable(otolith_latency_probe latency_probe.cpp)
target_link_libraries(otolith_latency_probe PRIVATE otolith_server)
add_executable(otolith_soak soak.cpp)
target_link_libraries(otolith_soak PRIVATE otolith_server)
set_target_properties(otolith_bench otolith_latency_probe otolith_soak PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_executable(otolith_qp_bench qp_bench.cpp)
target_link_libraries(otolith_qp_bench PRIVATE otolith_controllers benchmark::benchmark ${CMAKE_DL_LIBS})
set_target_properties(otolith_qp_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
