# aga_core: physics and numerics. Pure, deterministic, no I/O, no globals.
file(GLOB_RECURSE AGA_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(aga_core ${AGA_CORE_SOURCES})
add_library(aga::core ALIAS aga_core)
target_include_directories(aga_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>)
target_link_libraries(aga_core PUBLIC Eigen3::Eigen PRIVATE aga_warnings Pagmo::pagmo)
