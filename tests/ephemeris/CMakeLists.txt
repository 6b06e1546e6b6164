# Ephemeris tests: the reader against python3-jplephem (independent code), types 1/8 by
# self-consistency, time scales, the built-in fallback against DE405, the SPK writer.
file(GLOB AGA_EPHEMERIS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_program(AGA_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT AGA_SYSTEM_PYTHON3)
  find_program(AGA_SYSTEM_PYTHON3 NAMES python3)
endif()
aga_add_test(aga_ephemeris_tests SOURCES ${AGA_EPHEMERIS_TEST_SOURCES}
  ${PROJECT_SOURCE_DIR}/tools/ephemeris_commands.cpp
  LIBS aga::ephemeris nlohmann_json::nlohmann_json PkgConfig::ERFA Threads::Threads)
target_include_directories(aga_ephemeris_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_compile_definitions(aga_ephemeris_tests PRIVATE
  AGA_PYTHON3="${AGA_SYSTEM_PYTHON3}"
  AGA_JPLEPHEM_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/jplephem_reference.py")
# The whole suite as one CTest entry too, so `ctest -R ephemeris` selects it by name
# (the gtest-discovered entries are named Suite.Test).
add_test(NAME ephemeris_all COMMAND aga_ephemeris_tests)
set_tests_properties(ephemeris_all PROPERTIES TIMEOUT 120)
# The download script is for machines with internet access; tests only check that it parses.
find_program(AGA_BASH bash)
if(AGA_BASH)
  add_test(NAME ephemeris_download_script_syntax COMMAND ${AGA_BASH} -n ${PROJECT_SOURCE_DIR}/kernels/download.sh)
endif()
