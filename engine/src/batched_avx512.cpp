// The batched kernel's step loop for AVX-512 (8 double lanes; this file alone is compiled with
// -mavx512f -mavx512dq -mavx512bw -mavx512vl; batched_kernel.cpp calls it only when the CPU
// reports all four).
#define DRIVEPOP_RUN_LANES run_lanes_avx512
#define DRIVEPOP_LANES 8
#define DRIVEPOP_FLOAT_STATE 0
#include "batched_body.inc"
