# Server tests: the store directly, and end-to-end against a real agad subprocess.
if(TARGET agad)
  aga_add_test(aga_server_tests
    SOURCES test_store.cpp test_daemon.cpp test_security.cpp test_viewer_routes.cpp test_sweep_daemon.cpp test_error_policy.cpp test_worker_outage.cpp daemon_process.cpp
    LIBS aga::server aga::api PkgConfig::HTTPLIB SQLite::SQLite3 Threads::Threads)
  # The end-to-end tests run the binary, so building the tests builds the daemon.
  add_dependencies(aga_server_tests agad aga)

  # A real PostgreSQL server for the store conformance suite and the multi-host test: started
  # by scripts/pg-local.sh in the build folder before the tests that need it, stopped after.
  set(AGA_TEST_PG_DIR ${PROJECT_BINARY_DIR}/pg-test)
  add_test(NAME pg_cluster_start COMMAND ${PROJECT_SOURCE_DIR}/scripts/pg-local.sh start ${AGA_TEST_PG_DIR})
  add_test(NAME pg_cluster_stop COMMAND ${PROJECT_SOURCE_DIR}/scripts/pg-local.sh stop ${AGA_TEST_PG_DIR})
  set_tests_properties(pg_cluster_start PROPERTIES FIXTURES_SETUP pg_cluster TIMEOUT 120)
  set_tests_properties(pg_cluster_stop PROPERTIES FIXTURES_CLEANUP pg_cluster TIMEOUT 60)

  add_executable(aga_store_conformance_tests test_store_conformance.cpp daemon_process.cpp)
  target_link_libraries(aga_store_conformance_tests PRIVATE aga::server aga::api PkgConfig::HTTPLIB
    PkgConfig::LIBPQ SQLite::SQLite3 Threads::Threads GTest::gtest_main aga_warnings)
  target_compile_definitions(aga_store_conformance_tests PRIVATE
    AGA_SOURCE_DIR="${PROJECT_SOURCE_DIR}" AGA_TEST_DATA_DIR="${AGA_TEST_DATA_DIR}"
    AGA_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(aga_store_conformance_tests DISCOVERY_TIMEOUT 60
    PROPERTIES FIXTURES_REQUIRED pg_cluster ENVIRONMENT "AGA_TEST_PG_URI_FILE=${AGA_TEST_PG_DIR}/uri")

  # Three hosts on one PostgreSQL, one killed and one cut off (docs/scale.md); it starts its
  # own cluster, listening on the veth addresses of the hosts' network namespaces.
  add_test(NAME multihost_postgresql
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/multihost_test.py $<TARGET_FILE:agad>
            ${PROJECT_SOURCE_DIR}/scripts/pg-local.sh ${PROJECT_BINARY_DIR}/multihost)
  # About 1 min on an idle machine; 5 min measured with three other builds and tests sharing the cores.
  set_tests_properties(multihost_postgresql PROPERTIES TIMEOUT 900)

  # PostgreSQL stopped and restarted under two hosts and a submitting load: 503 store_unavailable,
  # readiness, the outage logged once, every accepted job run once (docs/reliability.md). ~15 s.
  add_test(NAME pg_outage
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/pg_outage_test.py $<TARGET_FILE:agad>
            ${PROJECT_SOURCE_DIR}/scripts/pg-local.sh ${PROJECT_BINARY_DIR}/pg_outage)
  set_tests_properties(pg_outage PROPERTIES TIMEOUT 300)

  # A real one-node Slurm (slurmctld, slurmd, munged; scripts/slurm-local.sh) for the Slurm
  # executor's test: started in the build folder before it, stopped after.
  set(AGA_TEST_SLURM_DIR ${PROJECT_BINARY_DIR}/slurm-test)
  add_test(NAME slurm_cluster_start COMMAND ${PROJECT_SOURCE_DIR}/scripts/slurm-local.sh start ${AGA_TEST_SLURM_DIR})
  add_test(NAME slurm_cluster_stop COMMAND ${PROJECT_SOURCE_DIR}/scripts/slurm-local.sh stop ${AGA_TEST_SLURM_DIR})
  set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster TIMEOUT 120 LABELS slurm)
  set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster TIMEOUT 60 LABELS slurm)
  # agad --executor slurm on PostgreSQL: a 200-case sweep and a chunked Monte Carlo as job arrays
  # of `aga task` elements (one scancelled, one SIGKILLed), DELETE, bad settings (docs/scale.md).
  add_test(NAME slurm_executor
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.py $<TARGET_FILE:agad> $<TARGET_FILE:aga>
            ${AGA_TEST_PG_DIR}/uri ${AGA_TEST_SLURM_DIR} ${PROJECT_BINARY_DIR}/slurm-executor)
  set_tests_properties(slurm_executor PROPERTIES FIXTURES_REQUIRED "pg_cluster;slurm_cluster"
    LABELS slurm TIMEOUT 900)

  # `aga task` on a SQLite store without agad: one task, --until-empty, bad job, store errors.
  add_test(NAME aga_task_worker
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/task_worker_test.py $<TARGET_FILE:agad> $<TARGET_FILE:aga>
            ${PROJECT_BINARY_DIR}/task-worker)
  set_tests_properties(aga_task_worker PROPERTIES TIMEOUT 300)

  # A minute of the soak (tests/server/soak.py; the 30-minute run is manual, docs/reliability.md):
  # simulate and sweep jobs submitted, polled and fetched beside one abusive client of each kind
  # (chunked oversize, slow headers, slow bodies, smuggling framings, an idempotency storm, deep
  # JSON): no job lost, no 5xx, every abuse answered as documented. About 75 s, two cores' worth.
  add_test(NAME soak_short
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/soak.py $<TARGET_FILE:agad> --minutes 1)
  set_tests_properties(soak_short PROPERTIES TIMEOUT 300 LABELS soak)

  # The committed bad-input corpus (tests/badinput, generate.py; docs/reliability.md) posted to a
  # real agad: every case a 4xx naming its field, no 5xx, no crash.
  add_test(NAME bad_input_corpus
    COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/badinput/run_corpus.py $<TARGET_FILE:agad>)
  set_tests_properties(bad_input_corpus PROPERTIES TIMEOUT 300)

  add_test(NAME python_client
    COMMAND python3 -m unittest discover -s ${PROJECT_SOURCE_DIR}/clients/python/tests
            -t ${PROJECT_SOURCE_DIR}/clients/python)
  set_tests_properties(python_client PROPERTIES
    ENVIRONMENT "AGAD=${PROJECT_BINARY_DIR}/server/agad;PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python;AGA_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 180)
endif()
