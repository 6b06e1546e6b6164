# agad --kernels end to end: the loaded kernels serve a job's Sun, and a bad kernel stops start-up.
add_test(NAME daemon_kernels
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_daemon_kernels.py
          ${PROJECT_BINARY_DIR}/server/agad ${PROJECT_SOURCE_DIR}/examples/rosetta_sun.json
          ${AGA_TEST_DATA_DIR}/kernels/de405s_littleendian.bsp)
# A montecarlo reference given as an optimize job id, resolved by the daemon at submission.
add_test(NAME daemon_reference_by_job
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_by_job.py
          ${PROJECT_BINARY_DIR}/server/agad ${PROJECT_SOURCE_DIR}/examples/optimize_mars_9kms.json
          ${PROJECT_SOURCE_DIR}/examples/montecarlo_mars_drag_tracking.json)
