# Own executable: it replaces the global operator new to count allocations.
aga_add_test(aga_alloc_tests SOURCES test_no_step_allocation.cpp LIBS aga::api)
