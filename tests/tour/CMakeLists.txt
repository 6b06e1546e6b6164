# Multiple gravity-assist tours: the flyby models, JPL's approximate elements, GTOP's Cassini1, the
# tour job.
aga_add_test(aga_tour_tests SOURCES test_tour_core.cpp test_tour_job.cpp LIBS aga::api)
# aga run --oem of a tour: one OEM segment per leg, read back against the result (test_tour_oem.py).
add_test(NAME tour_oem
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_tour_oem.py --aga $<TARGET_FILE:aga> --source ${PROJECT_SOURCE_DIR})
