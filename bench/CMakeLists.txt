file(GLOB AGA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${AGA_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE aga::api benchmark::benchmark aga_warnings)
  target_compile_definitions(${name} PRIVATE AGA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The job store's own cost per job needs the server library too.
if(TARGET bench_store)
  target_link_libraries(bench_store PRIVATE aga::server)
endif()
# The peer benchmark, briefly: it runs, every pass leaves the atmosphere in both codes, and the
# two codes' references agree (bench_peer.cpp reports an error otherwise, which fails the test).
if(AGA_BUILD_TESTS AND TARGET bench_peer)
  add_test(NAME bench_peer_smoke
           COMMAND bench_peer --benchmark_min_time=0.001 --benchmark_repetitions=1)
  set_tests_properties(bench_peer_smoke PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED" LABELS bench)
endif()
# The lanes' sweep benchmark, briefly: it runs and every pass leaves the atmosphere in each code.
if(AGA_BUILD_TESTS AND TARGET bench_batch)
  add_test(NAME bench_batch_smoke
           COMMAND bench_batch --benchmark_min_time=0.001 --benchmark_repetitions=1)
  set_tests_properties(bench_batch_smoke PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED" LABELS bench)
endif()
