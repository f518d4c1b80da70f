cmake_minimum_required(VERSION 3.25)
project(drivepop VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Monte Carlo engine for populations of drivers (Carson 1975 strategy model)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DRIVEPOP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DRIVEPOP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DRIVEPOP_WERROR "Treat compiler warnings as errors" OFF)
option(DRIVEPOP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DRIVEPOP_MPI "Distributed sweeps: OpenMPI and parallel HDF5 (docs/distributed.md)" OFF)
option(DRIVEPOP_MPI_TESTS_ALONE "With DRIVEPOP_MPI: the distributed sweep's seven test files also in an executable of their own, drivepop_mpi_tests (tests mpi.*; scripts/test-mpi.sh builds it alone)" OFF)
option(DRIVEPOP_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(DRIVEPOP_PYTHON "Build the Python module drivepop when pybind11 and the Python headers are found (docs/python.md)" ON)
option(DRIVEPOP_UNITY_TESTS "Compile each test executable's sources in batches (CMake unity build): the suite's headers are parsed once a batch" ON)
option(DRIVEPOP_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies DRIVEPOP_SANITIZE)" OFF)
if(DRIVEPOP_FUZZ)
  set(DRIVEPOP_SANITIZE ON)
endif()
if(DRIVEPOP_SANITIZE AND DRIVEPOP_SANITIZE_THREAD)
  message(FATAL_ERROR "DRIVEPOP_SANITIZE and DRIVEPOP_SANITIZE_THREAD exclude each other")
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# All dependencies come from Debian 12's packages (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
# The serial build takes Debian's serial HDF5 (h5cc) even when libhdf5-openmpi-dev is
# installed too; DRIVEPOP_MPI takes the parallel one (h5pcc, .../hdf5/openmpi) and OpenMPI.
if(DRIVEPOP_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
  set(HDF5_PREFER_PARALLEL TRUE)
else()
  set(HDF5_PREFER_PARALLEL FALSE)
endif()
find_package(HDF5 REQUIRED COMPONENTS C HL)
if(DRIVEPOP_MPI AND NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "DRIVEPOP_MPI=ON needs a parallel HDF5 (Debian: libhdf5-openmpi-dev, "
                      "scripts/install-deps.sh --mpi); found ${HDF5_C_LIBRARIES}")
endif()
if(NOT DRIVEPOP_MPI AND HDF5_IS_PARALLEL)
  message(FATAL_ERROR "the serial build found a parallel HDF5 (${HDF5_C_LIBRARIES}); "
                      "configure with -DDRIVEPOP_MPI=ON or point HDF5_ROOT at the serial one")
endif()
message(STATUS "drivepop: HDF5 ${HDF5_VERSION} ${HDF5_C_LIBRARIES} (parallel: ${HDF5_IS_PARALLEL})")
find_package(Boost 1.74 REQUIRED COMPONENTS random)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
# OpenDRIVE road files (analysis/config/opendrive.cpp); Debian's package names its target
# pugixml::pugixml (the bare `pugixml` only for requests below 1.11).
find_package(pugixml 1.11 REQUIRED)

add_library(drivepop_warnings INTERFACE)
target_compile_options(drivepop_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  # GCC 12 false positive in std::string concatenation (GCC bug 105329); clang has no such flag
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
  $<$<BOOL:${DRIVEPOP_WERROR}>:-Werror>)
# Sanitizer findings stop the program (-fno-sanitize-recover): a test cannot pass over one.
if(DRIVEPOP_SANITIZE)
  target_compile_options(drivepop_warnings INTERFACE -fsanitize=address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(drivepop_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(DRIVEPOP_SANITIZE_THREAD)
  target_compile_options(drivepop_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(drivepop_warnings INTERFACE -fsanitize=thread)
endif()
install(TARGETS drivepop_warnings EXPORT drivepopTargets)

add_subdirectory(support)
add_subdirectory(engine)
add_subdirectory(population)
add_subdirectory(analysis)
add_subdirectory(app)
if(DRIVEPOP_PYTHON)
  add_subdirectory(python)
endif()

# libFuzzer's coverage instrumentation only where the fuzz targets' inputs are parsed and
# checked (the configuration, the CSV tables, the model file, the driver's and the loop's
# validation): the rest of the sanitizer build, whose whole suite the asan stage runs, stays
# free of its cost.
if(DRIVEPOP_FUZZ)
  file(GLOB DRIVEPOP_FUZZED_ANALYSIS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/analysis/src/config/*.cpp)
  set_source_files_properties(${DRIVEPOP_FUZZED_ANALYSIS}
    DIRECTORY ${PROJECT_SOURCE_DIR}/analysis PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  set_source_files_properties(
    ${PROJECT_SOURCE_DIR}/population/src/tables.cpp ${PROJECT_SOURCE_DIR}/population/src/model_file.cpp
    ${PROJECT_SOURCE_DIR}/population/src/model.cpp
    DIRECTORY ${PROJECT_SOURCE_DIR}/population PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/engine/src/driver.cpp
    ${PROJECT_SOURCE_DIR}/engine/src/closed_loop.cpp
    DIRECTORY ${PROJECT_SOURCE_DIR}/engine PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()

if(DRIVEPOP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DRIVEPOP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DRIVEPOP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Installed, exported CMake package: find_package(drivepop) in another project.
install(EXPORT drivepopTargets NAMESPACE drivepop:: FILE drivepopTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drivepop)
configure_package_config_file(cmake/drivepopConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/drivepopConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drivepop)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/drivepopConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/drivepopConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/drivepopConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drivepop)
