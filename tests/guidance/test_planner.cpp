// Planner tests: see below.
#include <gtest/gtest.h>
