# Start-up: no program links libpagmo (its static initialisation cost every start 0.26-0.35 s and
# 37 MB, docs/performance.md, "Start-up"); the optimisations load the module libaga_pagmo.so on
# first use, validation never needs it, and a missing module is a clear run failure.
add_test(NAME startup_programs_do_not_link_pagmo
  COMMAND sh -c "ldd '$<TARGET_FILE:aga>' '$<TARGET_FILE:agad>' '$<TARGET_FILE:aga-task>'")
set_tests_properties(startup_programs_do_not_link_pagmo PROPERTIES
  PASS_REGULAR_EXPRESSION "libc\\.so" FAIL_REGULAR_EXPRESSION "libpagmo|not found")

# `aga` links none of the store's libraries (SQLite, libpq, cpp-httplib and what they bring: 35
# shared libraries loaded at every command instead of 7, docs/performance.md, "Start-up"): only
# aga-task, which `aga task` execs, does.
add_test(NAME startup_aga_does_not_link_the_store
  COMMAND sh -c "ldd '$<TARGET_FILE:aga>'")
set_tests_properties(startup_aga_does_not_link_the_store PROPERTIES
  PASS_REGULAR_EXPRESSION "libc\\.so" FAIL_REGULAR_EXPRESSION "libpq|libsqlite3|libcpp-httplib|libssl|not found")

# `aga task ARGS` is `aga-task ARGS`: the same usage, and the same exit status 2 without --db.
add_test(NAME startup_aga_task_execs_the_worker
  COMMAND sh -c "'$<TARGET_FILE:aga>' task --until-empty; echo \"exit status $?\"")
set_tests_properties(startup_aga_task_execs_the_worker PROPERTIES
  PASS_REGULAR_EXPRESSION "--db is required.*usage: aga task.*exit status 2")

# $AGA_PAGMO_MODULE, when set, is the only place looked at: a path that does not exist makes
# the module missing.
set(startup_missing_module "AGA_PAGMO_MODULE=${CMAKE_CURRENT_BINARY_DIR}/no-such-dir/libaga_pagmo.so")
add_test(NAME startup_validate_needs_no_module
  COMMAND $<TARGET_FILE:aga> validate ${PROJECT_SOURCE_DIR}/examples/optimize_mars_9kms.json)
set_tests_properties(startup_validate_needs_no_module PROPERTIES ENVIRONMENT "${startup_missing_module}")

add_test(NAME startup_missing_module_fails_the_run
  COMMAND sh -c "'$<TARGET_FILE:aga>' run '${PROJECT_SOURCE_DIR}/examples/optimize_mars_9kms.json' --quiet; echo \"exit status $?\"")
set_tests_properties(startup_missing_module_fails_the_run PROPERTIES ENVIRONMENT "${startup_missing_module}"
  PASS_REGULAR_EXPRESSION "libaga_pagmo\\.so .*could not be loaded.*no-such-dir.*exit status 1")

add_test(NAME startup_missing_module_fails_the_tuner
  COMMAND sh -c "'$<TARGET_FILE:aga>' run '${PROJECT_SOURCE_DIR}/examples/montecarlo_mars_tuned.json' --quiet; echo \"exit status $?\"")
set_tests_properties(startup_missing_module_fails_the_tuner PROPERTIES ENVIRONMENT "${startup_missing_module}"
  PASS_REGULAR_EXPRESSION "libaga_pagmo\\.so .*could not be loaded.*exit status 1")
