aga_add_test(aga_guidance_tests SOURCES test_interpolation.cpp test_guidance.cpp test_planner.cpp test_islands.cpp LIBS aga::api)
