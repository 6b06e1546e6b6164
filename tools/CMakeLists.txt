# aga: the command line.
add_executable(aga aga.cpp ephemeris_commands.cpp)
# aga::server: `aga task` runs stored tasks with agad's worker code (WorkerPool::drain).
target_link_libraries(aga PRIVATE aga::api aga::ephemeris aga::server Threads::Threads aga_warnings)
