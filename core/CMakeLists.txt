# aga_core: physics and numerics. Pure, deterministic, no I/O, no globals.
file(GLOB_RECURSE AGA_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER AGA_CORE_SOURCES EXCLUDE REGEX "/src/planning/module/")
add_library(aga_core ${AGA_CORE_SOURCES})
add_library(aga::core ALIAS aga_core)
target_include_directories(aga_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>)
target_link_libraries(aga_core PUBLIC Eigen3::Eigen Threads::Threads ${CMAKE_DL_LIBS} PRIVATE aga_warnings)
# The lanes' kernel, once per instruction set (src/lanes/lane_kernel.inc): AVX2 in its own file,
# called only where the CPU has it (batch.cpp), the build's default in the other. No fused
# multiply-add in either, so that both give the same bits.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/lanes/lanes_avx2.cpp PROPERTIES
  COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/lanes/lanes_baseline.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")

# aga_pagmo: the island runner on pagmo2 (aga/planning/islands.hpp), the only code that links
# libpagmo. A module loaded with dlopen by planning::run_islands on the first optimisation, so
# that programs which never optimise do not pay libpagmo's static initialisation (about 0.3 s
# and 37 MB, docs/performance.md). It uses no symbol of aga_core: the problems come in as
# std::function, and it compiles its own copy of the executor (aga/executor.hpp; hidden, like
# every symbol of the module but its entry point). Found next to the executable, in the install
# layout's CMAKE_INSTALL_LIBDIR/aga, or (build tree) at its path compiled into aga_core;
# $AGA_PAGMO_MODULE overrides.
include(GNUInstallDirs)
add_library(aga_pagmo MODULE ${CMAKE_CURRENT_SOURCE_DIR}/src/planning/module/pagmo_islands.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/executor.cpp)
set_target_properties(aga_pagmo PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(aga_pagmo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aga_pagmo PRIVATE Pagmo::pagmo Threads::Threads aga_warnings)
add_dependencies(aga_core aga_pagmo)
file(RELATIVE_PATH AGA_PAGMO_INSTALL_RELDIR "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}/aga")
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/planning/islands.cpp PROPERTIES
  COMPILE_DEFINITIONS "AGA_PAGMO_INSTALL_RELDIR=\"${AGA_PAGMO_INSTALL_RELDIR}\";AGA_PAGMO_BUILD_MODULE=\"$<TARGET_FILE:aga_pagmo>\"")
install(TARGETS aga_pagmo LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/aga)
