// The batched kernel's step loop for AVX2 + FMA (this file alone is compiled with -mavx2 -mfma;
// batched_kernel.cpp calls it only when the CPU reports both).
#define DRIVEPOP_RUN_LANES run_lanes_avx2
#define DRIVEPOP_LANES 4
#define DRIVEPOP_FLOAT_STATE 0
#include "batched_body.inc"
