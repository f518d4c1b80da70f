// The batched kernel's step loop for baseline x86-64 (SSE2) or any other target.
#define DRIVEPOP_RUN_LANES run_lanes_generic
#define DRIVEPOP_LANES 2
#define DRIVEPOP_FLOAT_STATE 0
#include "batched_body.inc"
