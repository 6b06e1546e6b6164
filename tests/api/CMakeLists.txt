
aga_add_test(aga_api_tests SOURCES test_validation.cpp test_jobs.cpp test_job_lifecycle.cpp test_file_policy.cpp test_sweep.cpp test_corridor.cpp test_fan_out.cpp test_model_builds.cpp test_failure.cpp test_read_once.cpp test_warnings.cpp test_headline.cpp LIBS aga::api)
add_dependencies(aga_api_tests aga)
# The JSON Schemas (/v1/schemas, aga schema) against python3-jsonschema and the daemon.
add_test(NAME api_schemas
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_schemas.py
          --agad $<TARGET_FILE:agad> --aga $<TARGET_FILE:aga> --source ${PROJECT_SOURCE_DIR})
set_tests_properties(api_schemas PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
