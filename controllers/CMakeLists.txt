# controllers/: the motion-cueing library. Frames, vestibular models, platform limits, vehicle
# model, algorithms. It never includes DDS, HTTP or YAML headers.
file(GLOB OTOLITH_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
# The oracle (offline whole-drive optimum, eval only) is its own library: it alone links IPOPT.
list(FILTER OTOLITH_CONTROLLER_SOURCES EXCLUDE REGEX "/controllers/oracle/[^/]*$")
add_library(otolith_controllers STATIC ${OTOLITH_CONTROLLER_SOURCES})
target_include_directories(otolith_controllers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otolith_controllers PUBLIC Eigen3::Eigen)
target_compile_options(otolith_controllers PRIVATE ${OTOLITH_WARNINGS})
set_target_properties(otolith_controllers PROPERTIES POSITION_INDEPENDENT_CODE ON)

# SLICOT (Riccati equations, SB02OD) is Fortran: link it with LAPACK/BLAS and the Fortran runtime.
find_library(SLICOT_LIBRARY slicot REQUIRED)
find_package(LAPACK REQUIRED)
target_link_libraries(otolith_controllers PUBLIC ${SLICOT_LIBRARY} LAPACK::LAPACK gfortran)

# The oracle: one sparse QP over the whole drive, solved by IPOPT (coinor-libipopt-dev, MUMPS).
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
file(GLOB OTOLITH_ORACLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/oracle/*.cpp)
add_library(otolith_oracle STATIC ${OTOLITH_ORACLE_SOURCES})
target_link_libraries(otolith_oracle PUBLIC otolith_controllers PRIVATE PkgConfig::IPOPT)
target_compile_options(otolith_oracle PRIVATE ${OTOLITH_WARNINGS})
set_target_properties(otolith_oracle PROPERTIES POSITION_INDEPENDENT_CODE ON)
