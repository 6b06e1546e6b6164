# aga: the command line.
add_executable(aga aga.cpp ephemeris_commands.cpp)
target_link_libraries(aga PRIVATE aga::api aga::ephemeris aga_warnings)
