aga_add_test(aga_validation_tests SOURCES test_seed_tables.cpp LIBS aga::api)
