# Tests mirror the source folders: tests/<lib>/[<concern>/]<file>_test.cpp tests
# <lib>/src/[<concern>/]<file>.cpp.
find_package(GTest REQUIRED)
include(GoogleTest)

function(drivepop_test_folder folder)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  set(target drivepop_${folder}_tests)
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main drivepop_warnings)
  target_compile_definitions(${target} PRIVATE
    DRIVEPOP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/${folder}"
    DRIVEPOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DRIVEPOP_BINARY="$<TARGET_FILE:drivepop>")
  if(TARGET drivepop)
    add_dependencies(${target} drivepop)  # tests that run the binary
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder})
endfunction()

drivepop_test_folder(engine drivepop_engine)
drivepop_test_folder(population drivepop_population)
drivepop_test_folder(analysis drivepop_analysis)
drivepop_test_folder(app drivepop_analysis)

# A separate project consumes the installed package through find_package(drivepop).
add_test(NAME package.find_package_consumer
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_consumer
          -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.cmake)
set_tests_properties(package.find_package_consumer PROPERTIES LABELS package TIMEOUT 600)

# Each example study runs at small size and its plotting script renders non-trivial PNG maps.
# Debian's python3 (python3-h5py, python3-matplotlib), not whatever python3 comes first on PATH.
find_program(DRIVEPOP_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DRIVEPOP_PYTHON3)
  find_program(DRIVEPOP_PYTHON3 python3 REQUIRED)
endif()
foreach(example population_stability vehicle_design_whatif)
  add_test(NAME examples.${example}
    COMMAND ${CMAKE_COMMAND} -DDRIVEPOP=$<TARGET_FILE:drivepop> -DPYTHON=${DRIVEPOP_PYTHON3}
            -DEXAMPLE=${PROJECT_SOURCE_DIR}/examples/${example}.toml
            -DPLOT=${PROJECT_SOURCE_DIR}/examples/plot_stability_maps.py
            -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/examples/check_pngs.py
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/examples/${example}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/examples/run_example.cmake)
  set_tests_properties(examples.${example} PROPERTIES LABELS examples TIMEOUT 600)
endforeach()

# tests/engine/reference_linear_loop.csv (the engine's independent reference) is what the
# independent SciPy model (tests/engine/reference/reference_model.py) computes, to its digits.
add_test(NAME engine.reference_linear_loop_regenerates
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference/check_reference_linear_loop.py
          ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference_linear_loop.csv)
set_tests_properties(engine.reference_linear_loop_regenerates PROPERTIES LABELS engine TIMEOUT 120)
