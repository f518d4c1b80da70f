// The batched kernel's float-state step loop for AVX2 + FMA (8 float lanes; this file is
// compiled with -mavx2 -mfma; batched_kernel.cpp calls it only when the CPU reports both).
#define DRIVEPOP_RUN_LANES run_lanes_avx2_f32
#define DRIVEPOP_LANES 4
#define DRIVEPOP_FLOAT_STATE 1
#include "batched_body.inc"
