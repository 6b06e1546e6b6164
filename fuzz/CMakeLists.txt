# Fuzz targets of the parsers and of agad's HTTP request path (docs/reliability.md, "Fuzzing"). With
# clang and -DAGA_FUZZ=ON each is a libFuzzer binary (fuzz_NAME) with ASan + UBSan, run by
# scripts/fuzz.sh NAME SECONDS; with any compiler each also builds as fuzz_NAME_replay, which runs
# saved inputs (the regression ctests: fuzz/regressions/NAME/, the crashing inputs found so far, and
# the seed corpus).
set(AGA_FUZZ_TARGETS job_json spk text_kernel csv mesh http)
set(AGA_FUZZ_LIBS_job_json aga::api)
set(AGA_FUZZ_LIBS_spk aga::ephemeris)
set(AGA_FUZZ_LIBS_text_kernel aga::ephemeris)
set(AGA_FUZZ_LIBS_csv aga::core)
set(AGA_FUZZ_LIBS_mesh aga::core)
# A real Service on 127.0.0.1 inside the fuzzer (fuzz_http.cpp).
set(AGA_FUZZ_LIBS_http aga::server Threads::Threads)
foreach(t ${AGA_FUZZ_TARGETS})
  if(AGA_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${t} PRIVATE ${AGA_FUZZ_LIBS_${t}})
  endif()
  if(AGA_BUILD_TESTS)
    add_executable(fuzz_${t}_replay fuzz_${t}.cpp driver.cpp)
    target_link_libraries(fuzz_${t}_replay PRIVATE ${AGA_FUZZ_LIBS_${t}})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      add_test(NAME fuzz_regressions_${t}
        COMMAND fuzz_${t}_replay ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      set_tests_properties(fuzz_regressions_${t} PROPERTIES TIMEOUT 120)
    endif()
  endif()
endforeach()
