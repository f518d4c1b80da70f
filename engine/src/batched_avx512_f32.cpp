// The batched kernel's float-state step loop for AVX-512 (16 float lanes; this file is compiled
// with -mavx512f -mavx512dq -mavx512bw -mavx512vl; batched_kernel.cpp calls it only when the
// CPU reports all four).
#define DRIVEPOP_RUN_LANES run_lanes_avx512_f32
#define DRIVEPOP_LANES 8
#define DRIVEPOP_FLOAT_STATE 1
#include "batched_body.inc"
