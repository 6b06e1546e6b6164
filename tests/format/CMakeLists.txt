# Unformatted code fails the suite: every tracked C++ file must match .clang-format
# (scripts/format.sh formats them; Debian's clang-format is installed by scripts/setup.sh).
add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
