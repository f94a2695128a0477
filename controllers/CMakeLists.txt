# controllers/: the motion-cueing library. Frames, vestibular models, platform limits, vehicle
# model, algorithms. It never includes DDS, HTTP or YAML headers.
file(GLOB OTOLITH_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(otolith_controllers STATIC ${OTOLITH_CONTROLLER_SOURCES})
target_include_directories(otolith_controllers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otolith_controllers PUBLIC Eigen3::Eigen)
target_compile_options(otolith_controllers PRIVATE ${OTOLITH_WARNINGS})
set_target_properties(otolith_controllers PROPERTIES POSITION_INDEPENDENT_CODE ON)

# SLICOT (Riccati equations, SB02OD) is Fortran: link it with LAPACK/BLAS and the Fortran runtime.
find_library(SLICOT_LIBRARY slicot REQUIRED)
find_package(LAPACK REQUIRED)
target_link_libraries(otolith_controllers PUBLIC ${SLICOT_LIBRARY} LAPACK::LAPACK gfortran)
