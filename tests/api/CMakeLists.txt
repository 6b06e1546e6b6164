
aga_add_test(aga_api_tests SOURCES test_validation.cpp test_jobs.cpp test_job_lifecycle.cpp test_file_policy.cpp test_sweep.cpp test_corridor.cpp test_fan_out.cpp LIBS aga::api)
add_dependencies(aga_api_tests aga)
