# The layering of docs/architecture.md ("Layers") checked on the sources, where CMake's link graph
# cannot see it: core without JSON, ephemeris or file I/O; server without a job type's result shape;
# api/src/jobs/patch.cpp under 400 lines; no function over 150 lines in api/ or core/ (Universal
# Ctags, installed by scripts/setup.sh).
add_test(NAME architecture_check
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_architecture.py ${PROJECT_SOURCE_DIR})
