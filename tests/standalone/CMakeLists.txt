# The repository stands alone: nothing user-facing points outside it, and the kernel fixtures are
# the files their README describes (md5).
add_test(NAME standalone_repository
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_standalone.py ${PROJECT_SOURCE_DIR})
