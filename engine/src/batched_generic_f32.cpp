// The batched kernel's float-state step loop for baseline x86-64 (SSE2: 4 float lanes) or any
// other target.
#define DRIVEPOP_RUN_LANES run_lanes_generic_f32
#define DRIVEPOP_LANES 2
#define DRIVEPOP_FLOAT_STATE 1
#include "batched_body.inc"
