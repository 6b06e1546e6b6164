aga_add_test(aga_validation_tests SOURCES test_seed_tables.cpp test_conventions.cpp LIBS aga::api)
# An independent implementation of the same pass in SciPy (Debian's python3-scipy).
add_test(NAME scipy_cross_check COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/scipy_mars_pass.py ${PROJECT_BINARY_DIR} --check)
# The Boost.odeint peer of bench/bench_peer.cpp against the project's equations of motion.
aga_add_test(aga_peer_tests SOURCES test_odeint_peer.cpp LIBS aga::core)
target_include_directories(aga_peer_tests PRIVATE ${PROJECT_SOURCE_DIR}/bench)
