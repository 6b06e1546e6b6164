cmake_minimum_required(VERSION 3.20)
project(aga VERSION 0.1.0 DESCRIPTION "Aerogravity-assist mission analysis" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AGA_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AGA_BUILD_BENCH "Build the Google Benchmark programs" ON)

# Sanitizer builds (docs/reliability.md, "Sanitizers"): -DAGA_SANITIZE=address,undefined or =thread
# instruments every target; scripts/test.sh runs the unit tests of a separate build so (build-asan,
# build-tsan).
set(AGA_SANITIZE "" CACHE STRING "sanitizers for every target, e.g. address,undefined or thread")
if(AGA_SANITIZE)
  add_compile_options(-fsanitize=${AGA_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=${AGA_SANITIZE})
endif()
# libFuzzer targets (fuzz/): clang only; they imply ASan + UBSan on every target.
option(AGA_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan)" OFF)
if(AGA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AGA_FUZZ needs clang (CXX=clang++): libFuzzer is part of clang")
  endif()
  if(NOT AGA_SANITIZE)
    add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer -g)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Pagmo REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ERFA REQUIRED IMPORTED_TARGET erfa)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The PostgreSQL job store (several agad hosts on one database): Debian's libpq-dev.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

# Warnings for our own targets only (third-party headers are system headers: /usr/include, and
# Eigen through its imported target's -isystem). AGA_WERROR makes them errors; scripts/test.sh
# (CI) turns it on for its Release build.
option(AGA_WERROR "Treat compiler warnings in the project's own targets as errors" OFF)
add_library(aga_warnings INTERFACE)
target_compile_options(aga_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports -Wrestrict inside libstdc++'s std::string (a memcpy of 2^63 bytes) for
  # `"literal" + std::string&&` once inlined at -O2/-O3: a false positive, a GCC 12 regression (GCC
  # bugzilla 105329), at dozens of message concatenations; clang does not report it.
  target_compile_options(aga_warnings INTERFACE -Wno-restrict)
endif()
if(AGA_WERROR)
  target_compile_options(aga_warnings INTERFACE -Werror)
endif()

configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/aga/version.hpp @ONLY)

add_subdirectory(core)
add_subdirectory(ephemeris)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(web)
add_subdirectory(tools)

# Install: the programs in CMAKE_INSTALL_BINDIR, the pagmo module in CMAKE_INSTALL_LIBDIR/aga
# (core/CMakeLists.txt), where planning::run_islands looks for it relative to the program.
include(GNUInstallDirs)
install(TARGETS aga aga-task RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET agad)
  install(TARGETS agad RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(AGA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(AGA_FUZZ OR AGA_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()

if(AGA_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
