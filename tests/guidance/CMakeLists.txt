aga_add_test(aga_guidance_tests SOURCES test_interpolation.cpp test_guidance.cpp test_planner.cpp test_islands.cpp LIBS aga::api)
aga_add_test(aga_predictor_corrector_tests SOURCES test_predictor_corrector.cpp test_montecarlo_success.cpp test_density_profiles.cpp LIBS aga::api)
