# The viewer in a real browser: Debian's chromium + chromium-driver driven by python3-selenium
# against a real agad (scripts/setup.sh installs all three). Without them the test reports
# itself skipped (exit 77) rather than passing.
add_test(NAME viewer_browser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.py
          --agad ${PROJECT_BINARY_DIR}/server/agad --web-root ${PROJECT_BINARY_DIR}/viewer
          --examples ${PROJECT_SOURCE_DIR}/examples)
set_tests_properties(viewer_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
# The daemon without a built viewer: / says so, and the API still answers.
add_test(NAME viewer_not_built
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.py
          --agad ${PROJECT_BINARY_DIR}/server/agad --not-built)
# Every example's job page as a report: a headline, the warnings, no raw JSON in a table cell,
# every axis with a unit, no horizontal overflow at 1,400 px (the slow examples scaled down).
add_test(NAME viewer_every_example
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.py --every-example
          --agad ${PROJECT_BINARY_DIR}/server/agad --web-root ${PROJECT_BINARY_DIR}/viewer
          --examples ${PROJECT_SOURCE_DIR}/examples
          --kernels ${PROJECT_SOURCE_DIR}/tests/data/kernels/de405s_littleendian.bsp)
set_tests_properties(viewer_every_example PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800)
