// The lanes kernel for the build's default instruction set (SSE2 on x86-64).
#define AGA_LANE_ISA baseline
#include "lane_kernel.inc"
