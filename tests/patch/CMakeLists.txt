aga_add_test(aga_patch_tests SOURCES test_patch_core.cpp test_patch_job.cpp LIBS aga::api)
