# aga: the command line.
add_executable(aga aga.cpp ephemeris_commands.cpp)
target_link_libraries(aga PRIVATE aga::api aga::ephemeris Threads::Threads aga_warnings)
# aga-task: what `aga task` execs; it runs stored tasks with agad's worker code (WorkerPool::drain),
# so it alone links aga::server and the store's libraries.
add_executable(aga-task aga_task.cpp)
target_link_libraries(aga-task PRIVATE aga::api aga::ephemeris aga::server Threads::Threads aga_warnings)
add_dependencies(aga aga-task)
