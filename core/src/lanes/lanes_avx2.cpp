// The lanes kernel with AVX2 (this file alone is compiled with -mavx2; batch.cpp calls it only
// where the CPU has it).
#define AGA_LANE_ISA avx2
#include "lane_kernel.inc"
