# Multiple gravity-assist tours: the flyby models, JPL's approximate elements, GTOP's Cassini1, the
# tour job.
aga_add_test(aga_tour_tests SOURCES test_tour_core.cpp test_tour_job.cpp test_tour_aga.cpp LIBS aga::api)
