aga_add_test(aga_patch_tests SOURCES test_patch_core.cpp test_patch_job.cpp LIBS aga::api)
# aga run --oem: the CCSDS OEM read back against the trajectory (tests/patch/test_oem.py).
add_test(NAME patch_oem
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_oem.py --aga $<TARGET_FILE:aga> --source ${PROJECT_SOURCE_DIR})
