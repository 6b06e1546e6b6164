# Golden documents (tests/golden/README.md): every example in examples/ run with `aga run` and
# compared with its recorded result document, so that moving code cannot change a result unnoticed.
# One test per example; the examples that take minutes carry the label golden_slow and run in
# scripts/test.sh's second ctest invocation.
set(AGA_GOLDEN_DIR ${CMAKE_CURRENT_SOURCE_DIR})
# Not a cache variable, so that the path always follows the source tree: a cached value would keep
# a stale folder in an existing build tree.
set(AGA_GOLDEN_KERNELS "${AGA_TEST_DATA_DIR}/kernels")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${AGA_GOLDEN_DIR}/manifest.json)
file(READ ${AGA_GOLDEN_DIR}/manifest.json golden_manifest)
string(JSON golden_count LENGTH "${golden_manifest}" examples)
math(EXPR golden_last "${golden_count} - 1")
set(golden_args --examples ${PROJECT_SOURCE_DIR}/examples --documents ${AGA_GOLDEN_DIR}/documents
    --manifest ${AGA_GOLDEN_DIR}/manifest.json)
foreach(i RANGE ${golden_last})
  string(JSON name MEMBER "${golden_manifest}" examples ${i})
  add_test(NAME golden_${name}
    COMMAND /usr/bin/python3 ${AGA_GOLDEN_DIR}/golden.py check ${name} --aga $<TARGET_FILE:aga>
            --kernel-dir ${AGA_GOLDEN_KERNELS} ${golden_args})
  string(JSON slow ERROR_VARIABLE no_slow GET "${golden_manifest}" examples ${name} slow)
  if(NOT no_slow AND slow)
    set_tests_properties(golden_${name} PROPERTIES LABELS "golden;golden_slow" TIMEOUT 1800)
  else()
    set_tests_properties(golden_${name} PROPERTIES LABELS golden)
  endif()
endforeach()
# Every example has a manifest entry and a recorded document (a new example cannot go untested).
add_test(NAME golden_complete COMMAND /usr/bin/python3 ${AGA_GOLDEN_DIR}/golden.py complete ${golden_args})
set_tests_properties(golden_complete PROPERTIES LABELS golden)
