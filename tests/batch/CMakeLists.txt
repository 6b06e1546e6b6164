# Passes in lanes (aga/batch.hpp) against the scalar pass; the lanes' internal headers are read
# from core/src.
aga_add_test(aga_batch_tests SOURCES test_batch.cpp LIBS aga::api)
target_include_directories(aga_batch_tests PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
