# Server tests: the store directly, and end-to-end against a real agad subprocess.
if(TARGET agad)
  aga_add_test(aga_server_tests
    SOURCES test_store.cpp test_daemon.cpp test_sweep_daemon.cpp daemon_process.cpp
    LIBS aga::server aga::api PkgConfig::HTTPLIB SQLite::SQLite3 Threads::Threads)
  # The end-to-end tests run the binary, so building the tests builds the daemon.
  add_dependencies(aga_server_tests agad)

  add_test(NAME python_client
    COMMAND python3 -m unittest discover -s ${PROJECT_SOURCE_DIR}/clients/python/tests
            -t ${PROJECT_SOURCE_DIR}/clients/python)
  set_tests_properties(python_client PROPERTIES
    ENVIRONMENT "AGAD=${PROJECT_BINARY_DIR}/server/agad;PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python;AGA_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 180)
endif()
