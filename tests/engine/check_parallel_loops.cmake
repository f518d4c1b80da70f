# Every parallel loop goes through engine/parallel.hpp (parallel_loop, pipeline_stage), whose
# wrappers state oneTBB's hand-offs to ThreadSanitizer. A direct tbb::parallel_for (or
# parallel_reduce, parallel_invoke, task_group) elsewhere would make the tsan stage report false
# races, so this check fails naming the file and line. The sweep's tbb::parallel_pipeline is the
# one allowed exception: its stages are bracketed by engine::pipeline_stage.
# Usage: cmake -DROOT=<source dir> -P check_parallel_loops.cmake
file(GLOB_RECURSE sources RELATIVE ${ROOT}
  ${ROOT}/engine/*.hpp ${ROOT}/engine/*.cpp ${ROOT}/engine/*.inc
  ${ROOT}/support/*.hpp ${ROOT}/support/*.cpp
  ${ROOT}/population/*.hpp ${ROOT}/population/*.cpp
  ${ROOT}/analysis/*.hpp ${ROOT}/analysis/*.cpp
  ${ROOT}/app/*.hpp ${ROOT}/app/*.cpp)
set(found "")
foreach(f IN LISTS sources)
  if(f STREQUAL "engine/include/drivepop/engine/parallel.hpp")
    continue()
  endif()
  file(STRINGS ${ROOT}/${f} lines REGEX "tbb::(parallel_for|parallel_reduce|parallel_invoke|parallel_for_each|parallel_deterministic_reduce|task_group|task_arena::execute)")
  foreach(line IN LISTS lines)
    string(STRIP "${line}" line)
    if(line MATCHES "^//")  # a comment that names the call
      continue()
    endif()
    string(APPEND found "\n  ${f}: ${line}")
  endforeach()
endforeach()
list(LENGTH sources n)
if(n LESS 20)
  message(FATAL_ERROR "check_parallel_loops: only ${n} sources under ${ROOT}: wrong ROOT?")
endif()
if(found)
  message(FATAL_ERROR "direct oneTBB loops outside engine/parallel.hpp (use engine::parallel_loop):${found}")
endif()
message(STATUS "check_parallel_loops: ${n} sources, every parallel loop through engine/parallel.hpp")
