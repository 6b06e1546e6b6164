# Aerodynamics (docs/aerodynamics.md): geometry, panel methods, databases, the aerodb job.
aga_add_test(aga_aero_tests
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/test_mesh.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_panel_methods.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_database.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_lazy_database.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_aerodb_job.cpp
  LIBS aga::core aga::api)
