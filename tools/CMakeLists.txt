# aga: the command line.
add_executable(aga aga.cpp)
target_link_libraries(aga PRIVATE aga::api aga_warnings)
