# drivepop::engine — vehicle and driver models, random processes, exact discretisation,
# the closed-loop stepper and its measures, linear stability. Depends on nothing of ours.
file(GLOB DRIVEPOP_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(drivepop_engine ${DRIVEPOP_ENGINE_SOURCES})
add_library(drivepop::engine ALIAS drivepop_engine)
set_target_properties(drivepop_engine PROPERTIES EXPORT_NAME engine OUTPUT_NAME drivepop_engine
                                                 POSITION_INDEPENDENT_CODE ON)
target_include_directories(drivepop_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(drivepop_engine PUBLIC Eigen3::Eigen Boost::random TBB::tbb
                                      PRIVATE $<BUILD_INTERFACE:drivepop_warnings>)
install(TARGETS drivepop_engine EXPORT drivepopTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# One arithmetic on every CPU path (docs/performance.md, "One arithmetic on every path"): no
# multiply-add is contracted into a fused one anywhere in the engine, so the generic, AVX2 and
# AVX-512 step loops round every operation the same way and give the same bits; whatever
# CXXFLAGS a build adds (-march=native, a non-x86 target with FMA) cannot change that.
target_compile_options(drivepop_engine PRIVATE -ffp-contract=off)

# The batched kernel's wide step loop, compiled three times per state precision: baseline
# (batched_generic.cpp, batched_generic_f32.cpp), AVX2 (batched_avx2.cpp, batched_avx2_f32.cpp)
# and AVX-512 F/DQ/BW/VL (batched_avx512.cpp, batched_avx512_f32.cpp), selected at run time by
# __builtin_cpu_supports. No -march=native.
# -Wno-psabi: GCC vector types wider than the baseline's registers; no ABI crosses these TUs.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" DRIVEPOP_COMPILER_HAS_AVX2)
check_cxx_compiler_flag("-mavx512f -mavx512dq -mavx512bw -mavx512vl" DRIVEPOP_COMPILER_HAS_AVX512)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/batched_generic.cpp
                            ${CMAKE_CURRENT_SOURCE_DIR}/src/batched_generic_f32.cpp
                            PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
set(DRIVEPOP_AVX2_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/batched_avx2.cpp
                          ${CMAKE_CURRENT_SOURCE_DIR}/src/batched_avx2_f32.cpp)
set(DRIVEPOP_AVX512_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/batched_avx512.cpp
                            ${CMAKE_CURRENT_SOURCE_DIR}/src/batched_avx512_f32.cpp)
if(DRIVEPOP_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(${DRIVEPOP_AVX2_SOURCES}
                              PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-Wno-psabi")
  target_compile_definitions(drivepop_engine PRIVATE DRIVEPOP_HAVE_AVX2_PATH)
else()
  set_source_files_properties(${DRIVEPOP_AVX2_SOURCES} PROPERTIES HEADER_FILE_ONLY ON)
endif()
if(DRIVEPOP_COMPILER_HAS_AVX2 AND DRIVEPOP_COMPILER_HAS_AVX512
   AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(
    ${DRIVEPOP_AVX512_SOURCES}
    PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-mavx512f;-mavx512dq;-mavx512bw;-mavx512vl;-Wno-psabi")
  target_compile_definitions(drivepop_engine PRIVATE DRIVEPOP_HAVE_AVX512_PATH)
else()
  set_source_files_properties(${DRIVEPOP_AVX512_SOURCES} PROPERTIES HEADER_FILE_ONLY ON)
endif()
