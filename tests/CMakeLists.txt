# Tests mirror the source folders: tests/<lib>/[<concern>/]<file>_test.cpp tests
# <lib>/src/[<concern>/]<file>.cpp.
find_package(GTest REQUIRED)
include(GoogleTest)

# The test-only drivepop: the program's code (app/) with the library's test seams set from the
# environment (tests/app/testing_seams.cpp); the kill, stop and resume tests run it.
add_executable(drivepop_testing $<TARGET_OBJECTS:drivepop_app_objects> app/testing_seams.cpp)
target_link_libraries(drivepop_testing PRIVATE drivepop_analysis drivepop_population
                      drivepop_engine CLI11::CLI11 tomlplusplus::tomlplusplus drivepop_warnings)

# Test sources compile in batches of eight (DRIVEPOP_UNITY_TESTS): most of a test unit's time is
# spent parsing GoogleTest, Eigen and the standard library, once a batch instead of once a file.
# Each test file is still written as its own unit (its helpers in an anonymous namespace, names
# distinct across the folder); GCC's -Wsubobject-linkage, which assumes an included file is a
# header, does not apply to a batch.
function(drivepop_unity_tests target)
  if(DRIVEPOP_UNITY_TESTS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
    target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>)
  endif()
endfunction()

# drivepop_test_executable(TARGET LABEL PREFIX SOURCES LIBS...): a GoogleTest executable whose
# tests are discovered with the name prefix PREFIX and labelled LABEL.
function(drivepop_test_executable target label prefix sources)
  add_executable(${target} ${sources})
  drivepop_unity_tests(${target})
  # Release: the test executables' own units at -O1 (after the -O3 of CMAKE_CXX_FLAGS_RELEASE,
  # so it wins); the libraries and programs they test stay at -O3. A batch's time goes to
  # GoogleTest's and Eigen's templates, which -O1 compiles about a quarter faster, and the
  # tests' own code is not where they spend their time. No -ffast-math either way, so the
  # tests' independent computations give the same bits at either level.
  target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-O1>)
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main drivepop_warnings)
  target_compile_definitions(${target} PRIVATE
    DRIVEPOP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/${label}"
    DRIVEPOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DRIVEPOP_BINARY="$<TARGET_FILE:drivepop>"
    DRIVEPOP_TESTING_BINARY="$<TARGET_FILE:drivepop_testing>")
  add_dependencies(${target} drivepop drivepop_testing)  # tests that run the binary
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${prefix}"
                       PROPERTIES LABELS ${label})
endfunction()

function(drivepop_test_folder folder)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(sources)
    drivepop_test_executable(drivepop_${folder}_tests ${folder} "" "${sources}" ${ARGN})
  endif()
endfunction()

drivepop_test_folder(support drivepop_support)
drivepop_test_folder(engine drivepop_engine)
drivepop_test_folder(population drivepop_population)
drivepop_test_folder(analysis drivepop_analysis)
drivepop_test_folder(app drivepop_analysis)

# The distributed sweep's tests in one executable of their own (scripts/test-mpi.sh builds and
# runs it alone), so that an MPI build of them alone compiles these seven test files rather than
# the whole suite; they run as mpi.<Suite>.<Test>. A whole MPI build (the test command's) runs
# the same tests in the analysis and app executables and leaves this one out.
if(DRIVEPOP_MPI AND DRIVEPOP_MPI_TESTS_ALONE)
  set(mpi_sources "")
  foreach(f analysis/sweep/plan_test analysis/sweep/reduce_test analysis/sweep/sweep_test
            analysis/sweep/writer_test app/sweep_cli_test app/sweep_mpi_test app/torture_test)
    list(APPEND mpi_sources ${CMAKE_CURRENT_SOURCE_DIR}/${f}.cpp)
  endforeach()
  drivepop_test_executable(drivepop_mpi_tests mpi "mpi." "${mpi_sources}" drivepop_analysis)
endif()

# Scheduling and stage labels of the slow discovered tests (test_schedule.cmake), included by
# ctest after the discovery files; the executables' paths tell it which were built.
set(schedule_paths "")
foreach(folder support engine population analysis app mpi)
  if(TARGET drivepop_${folder}_tests)
    string(APPEND schedule_paths "set(${folder}_tests \"$<TARGET_FILE:drivepop_${folder}_tests>\")\n")
  endif()
endforeach()
if(DRIVEPOP_MPI)
  string(APPEND schedule_paths "set(mpi_build ON)\n")
endif()
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_schedule_paths.cmake CONTENT "${schedule_paths}")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_CURRENT_BINARY_DIR}/test_schedule_paths.cmake ${CMAKE_CURRENT_SOURCE_DIR}/test_schedule.cmake)

# The batched kernel's AVX2 unit shares no inline or template definition with generic code.
# Not in sanitizer builds: clang's UBSan (-fsanitize=function) emits a weak typeinfo of the
# entry point's function type in every unit that takes its address, which this check would
# (rightly, in a plain build) flag; the plain Release build runs it.
if(NOT DRIVEPOP_SANITIZE AND NOT DRIVEPOP_SANITIZE_THREAD)
  add_test(NAME engine.avx2_unit_exports_one_symbol
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:drivepop_engine>,|>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/engine/check_avx2_symbols.cmake)
  set_tests_properties(engine.avx2_unit_exports_one_symbol PROPERTIES LABELS engine)
endif()

# Every parallel loop goes through engine/parallel.hpp (what the tsan stage relies on).
add_test(NAME engine.parallel_loops_go_through_engine_parallel
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/engine/check_parallel_loops.cmake)
set_tests_properties(engine.parallel_loops_go_through_engine_parallel PROPERTIES LABELS engine)

# A separate project consumes the installed package through find_package(drivepop).
add_test(NAME package.find_package_consumer
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_consumer
          -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_consumer.cmake)
set_tests_properties(package.find_package_consumer PROPERTIES LABELS package TIMEOUT 600 COST 4.8)

# Each example study runs at small size and its plotting script renders non-trivial PNG maps.
# Debian's python3 (python3-h5py, python3-matplotlib), not whatever python3 comes first on PATH.
find_program(DRIVEPOP_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DRIVEPOP_PYTHON3)
  find_program(DRIVEPOP_PYTHON3 python3 REQUIRED)
endif()

# Two test files of one folder share no file-scope name, whichever batch they fall in.
add_test(NAME tests.unity_batches_share_no_name
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/unity_names.py ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(tests.unity_batches_share_no_name PROPERTIES LABELS engine)

foreach(example population_stability vehicle_design_whatif)
  add_test(NAME examples.${example}
    COMMAND ${CMAKE_COMMAND} -DDRIVEPOP=$<TARGET_FILE:drivepop> -DPYTHON=${DRIVEPOP_PYTHON3}
            -DEXAMPLE=${PROJECT_SOURCE_DIR}/examples/${example}.toml
            -DPLOT=${PROJECT_SOURCE_DIR}/examples/plot_stability_maps.py
            -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/examples/check_pngs.py
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/examples/${example}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/examples/run_example.cmake)
  # The sweep and the plots of an example study; under the sanitizers the same sweep, stability
  # and writer code runs in SweepCli.* and StabilityMap.*.
  set_tests_properties(examples.${example} PROPERTIES LABELS "examples;slow_in_sanitizers"
                       TIMEOUT 600 COST 30)
endforeach()

# The stability example at small size: the command with a boundary, then its plots exist; and
# again with --populations, whose bands the boundary plot must draw (it says so).
add_test(NAME examples.stability_boundary
  COMMAND sh -c "mkdir -p \"$1\" && \"$2\" stability \"$3\" --n 200 --boundary vehicle.speed_ft_per_s --boundary-range 20,400 --bootstrap 50 --force --out \"$1/b.h5\" && \"$4\" \"$5\" \"$1/b.h5\" --outdir \"$1/plots\" && test -s \"$1/plots/boundary.png\" && test -s \"$1/plots/margins.png\" && test -s \"$1/plots/limit_cycles.png\" && test -s \"$1/plots/nyquist.png\" && \"$2\" stability \"$3\" --n 200 --boundary vehicle.speed_ft_per_s --boundary-range 20,400 --bootstrap 50 --populations 4 --force --out \"$1/p.h5\" && \"$4\" \"$5\" \"$1/p.h5\" --outdir \"$1/plots_populations\" > \"$1/plot_populations.log\" && grep -q 'bands over 4 refitted populations' \"$1/plot_populations.log\" && test -s \"$1/plots_populations/boundary.png\""
          sh ${CMAKE_CURRENT_BINARY_DIR}/examples/stability_boundary $<TARGET_FILE:drivepop>
          ${PROJECT_SOURCE_DIR}/examples/stability_boundary.toml ${DRIVEPOP_PYTHON3}
          ${PROJECT_SOURCE_DIR}/examples/plot_stability_boundary.py)
set_tests_properties(examples.stability_boundary PROPERTIES LABELS examples TIMEOUT 300 COST 6.4)

# The sensitivity example at small size: the command, then one bar chart per output, each a
# non-trivial PNG.
add_test(NAME examples.sensitivity
  COMMAND sh -c "mkdir -p \"$1\" && sed -e 's/^permutations = .*/permutations = 8/' -e 's/^variance_samples = .*/variance_samples = 60/' -e 's/^sobol_samples = .*/sobol_samples = 20/' -e 's/^max_runs = .*/max_runs = 3000/' -e 's/^bootstrap = .*/bootstrap = 20/' -e 's/^duration_s = .*/duration_s = 10.0/' \"$3\" > \"$1/small.toml\" && \"$2\" sensitivity \"$1/small.toml\" -q --force --out \"$1/s.h5\" && \"$4\" \"$5\" \"$1/s.h5\" --outdir \"$1/plots\" && \"$4\" \"$6\" \"$1/s.h5\" \"$1/plots\""
          sh ${CMAKE_CURRENT_BINARY_DIR}/examples/sensitivity $<TARGET_FILE:drivepop>
          ${PROJECT_SOURCE_DIR}/examples/sensitivity_default.toml ${DRIVEPOP_PYTHON3}
          ${PROJECT_SOURCE_DIR}/examples/plot_sensitivity.py
          ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_sensitivity.py)
set_tests_properties(examples.sensitivity PROPERTIES LABELS examples TIMEOUT 300 COST 11)

# The curve-negotiation map at small size (a 400 ft arc, 24 drivers): the sweep, its map (a
# non-blank PNG), and the oracle of docs/science/model.md ("Steady state on an arc"): Carson's
# compensatory driver rests 17-35 ft outside a 1000 ft curve at 80.67 ft/s, so every run departs.
add_test(NAME examples.curve_negotiation
  COMMAND sh -c "mkdir -p \"$1\" && sed -e 's/^arc_length_ft = .*/arc_length_ft = 400.0/' \"$3\" > \"$1/small.toml\" && \"$2\" sweep \"$1/small.toml\" --quiet --n 24 --warmup 5 --duration 12 --force --out \"$1/c.h5\" && \"$4\" \"$5\" \"$1/c.h5\" --out \"$1/map.png\" > \"$1/map.log\" && grep -q 'speed_ft_per_s=80.67 course.radius_ft=1000 anticipation.gain = 0: P(departure) = 1.000' \"$1/map.log\" && test $(grep -c 'P(departure)' \"$1/map.log\") -eq 60 && \"$4\" \"$6\" \"$1/map.png\""
          sh ${CMAKE_CURRENT_BINARY_DIR}/examples/curve_negotiation $<TARGET_FILE:drivepop>
          ${PROJECT_SOURCE_DIR}/examples/curve_negotiation.toml ${DRIVEPOP_PYTHON3}
          ${PROJECT_SOURCE_DIR}/examples/plot_curve_negotiation.py
          ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_figure.py)
# The course-band figures at small size: 20 drivers of the fitted population through the double
# lane change and through the clothoid curve, with anticipation and without, drawn together.
foreach(course iso3888 clothoid)
  add_test(NAME examples.course_bands_${course}
    COMMAND sh -c "rm -rf \"$1\" && mkdir -p \"$1\" && \"$2\" fit --out \"$1/m.toml\" > /dev/null && \"$2\" sample --model \"$1/m.toml\" --n 20 --seed 1 --out \"$1/d.csv\" > /dev/null && \"$2\" simulate --config \"$3\" --drivers \"$1/d.csv\" --history --out \"$1/a.h5\" > /dev/null && sed 's/^gain = .*/gain = 0.0/' \"$3\" > \"$1/comp.toml\" && \"$2\" simulate --config \"$1/comp.toml\" --drivers \"$1/d.csv\" --history --out \"$1/c.h5\" > /dev/null && \"$4\" \"$5\" \"$1/c.h5\" \"$1/a.h5\" --label compensatory --label anticipation --out \"$1/bands.png\" && \"$4\" \"$6\" \"$1/bands.png\""
            sh ${CMAKE_CURRENT_BINARY_DIR}/examples/course_bands_${course} $<TARGET_FILE:drivepop>
            ${PROJECT_SOURCE_DIR}/examples/course_bands_${course}.toml ${DRIVEPOP_PYTHON3}
            ${PROJECT_SOURCE_DIR}/examples/plot_course_bands.py
            ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_figure.py)
endforeach()
# The double lane change at small size: the figure, and the file's gates against its runs
# (tests/examples/check_gates.py: a run passed every gate exactly when it hit no cone lane side,
# and the summary's fraction is the runs').
add_test(NAME examples.double_lane_change
  COMMAND sh -c "mkdir -p \"$1\" && \"$2\" sweep \"$3\" --quiet --n 24 --force --out \"$1/d.h5\" && \"$4\" \"$5\" \"$1/d.h5\" --out \"$1/gates.png\" > \"$1/gates.log\" && test $(grep -c 'passed every gate' \"$1/gates.log\") -eq 18 && \"$4\" \"$6\" \"$1/gates.png\" && \"$4\" \"$7\" \"$1/d.h5\""
          sh ${CMAKE_CURRENT_BINARY_DIR}/examples/double_lane_change $<TARGET_FILE:drivepop>
          ${PROJECT_SOURCE_DIR}/examples/double_lane_change.toml ${DRIVEPOP_PYTHON3}
          ${PROJECT_SOURCE_DIR}/examples/plot_double_lane_change.py
          ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_figure.py
          ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_gates.py)
# Courses compared at small size (24 drivers): the sweep over a list of courses, then its file
# against the configuration (tests/examples/check_course_list.py: each variant's course, its
# length and end point computed from the [course] keys, the names, no per-segment datasets).
add_test(NAME examples.compare_courses
  COMMAND sh -c "mkdir -p \"$1\" && \"$2\" sweep \"$3\" --quiet --n 24 --force --out \"$1/c.h5\" && \"$4\" \"$5\" \"$1/c.h5\""
          sh ${CMAKE_CURRENT_BINARY_DIR}/examples/compare_courses $<TARGET_FILE:drivepop>
          ${PROJECT_SOURCE_DIR}/examples/compare_courses.toml ${DRIVEPOP_PYTHON3}
          ${CMAKE_CURRENT_SOURCE_DIR}/examples/check_course_list.py)
set_tests_properties(examples.curve_negotiation examples.course_bands_iso3888
  examples.course_bands_clothoid examples.double_lane_change examples.compare_courses
  PROPERTIES LABELS examples TIMEOUT 120 COST 3)

# Results files as labelled arrays (xarray + h5netcdf), the plot script on edge-case files, and
# the MATLAB snippet checked against a real file by h5dump (Octave has no h5read).
set(DRIVEPOP_EXAMPLES_WORK ${CMAKE_CURRENT_BINARY_DIR}/examples)
add_test(NAME examples.xarray_labelled_arrays
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/examples/xarray_labelled_test.py
          $<TARGET_FILE:drivepop> ${DRIVEPOP_EXAMPLES_WORK}/xarray
          ${PROJECT_SOURCE_DIR}/examples/xarray_quicklook.py)
add_test(NAME examples.plot_edge_cases
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/examples/plot_cases_test.py
          $<TARGET_FILE:drivepop> ${DRIVEPOP_EXAMPLES_WORK}/plot_cases
          ${PROJECT_SOURCE_DIR}/examples/plot_stability_maps.py)
set_tests_properties(examples.xarray_labelled_arrays examples.plot_edge_cases
  PROPERTIES LABELS examples TIMEOUT 300)
set_tests_properties(examples.xarray_labelled_arrays PROPERTIES FIXTURES_SETUP factorial_grid_file
  COST 4.9)
set_tests_properties(examples.plot_edge_cases PROPERTIES COST 8)
# The MATLAB reader, examples/read_results.m, run in Octave on that file and checked against h5py.
# Octave lacks h5read/h5readatt: tests/examples/octave/ gives them (test-only oct-files, built
# with mkoctfile against Debian's serial HDF5, the one octave itself links; an MPI build's
# parallel HDF5 writes the same file format). Not in the sanitizer builds: the check exercises
# none of the program's code that a sanitizer would see differently.
if(NOT DRIVEPOP_SANITIZE AND NOT DRIVEPOP_SANITIZE_THREAD)
  find_program(DRIVEPOP_OCTAVE_CLI octave-cli)
  find_program(DRIVEPOP_MKOCTFILE mkoctfile)
  set(oct_hdf5_include ${HDF5_C_INCLUDE_DIRS})
  set(hdf5_lib_dir "")  # mkoctfile takes -L/-l, not a library's path
  foreach(lib ${HDF5_C_LIBRARIES})
    if(lib MATCHES "/libhdf5\\.(so|a)$")
      get_filename_component(hdf5_lib_dir ${lib} DIRECTORY)
    endif()
  endforeach()
  if(HDF5_IS_PARALLEL)
    find_path(DRIVEPOP_SERIAL_HDF5_INCLUDE hdf5.h PATHS /usr/include/hdf5/serial NO_DEFAULT_PATH)
    find_library(DRIVEPOP_SERIAL_HDF5_LIBRARY hdf5
      PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/hdf5/serial NO_DEFAULT_PATH)
    set(oct_hdf5_include ${DRIVEPOP_SERIAL_HDF5_INCLUDE})
    get_filename_component(hdf5_lib_dir "${DRIVEPOP_SERIAL_HDF5_LIBRARY}" DIRECTORY)
  endif()
  if(DRIVEPOP_OCTAVE_CLI AND DRIVEPOP_MKOCTFILE AND oct_hdf5_include AND hdf5_lib_dir)
    set(oct_dir ${CMAKE_CURRENT_BINARY_DIR}/octave)
    set(oct_files "")
    foreach(fn h5read h5readatt)
      add_custom_command(OUTPUT ${oct_dir}/${fn}.oct
        COMMAND ${CMAKE_COMMAND} -E make_directory ${oct_dir}
        COMMAND ${DRIVEPOP_MKOCTFILE} "-I$<JOIN:${oct_hdf5_include},;-I>"
                ${CMAKE_CURRENT_SOURCE_DIR}/examples/octave/${fn}.cc -o ${oct_dir}/${fn}.oct
                -L${hdf5_lib_dir} -lhdf5
        DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/octave/${fn}.cc
                ${CMAKE_CURRENT_SOURCE_DIR}/examples/octave/h5_octave.hpp
        COMMAND_EXPAND_LISTS VERBATIM)
      list(APPEND oct_files ${oct_dir}/${fn}.oct)
    endforeach()
    add_custom_target(drivepop_octave_h5 ALL DEPENDS ${oct_files})
    add_test(NAME examples.matlab_snippet
      COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/examples/octave_read_results.py
              ${DRIVEPOP_OCTAVE_CLI} ${oct_dir} ${PROJECT_SOURCE_DIR}/examples/read_results.m
              ${DRIVEPOP_EXAMPLES_WORK}/xarray/grid.h5)
  else()
    add_test(NAME examples.matlab_snippet COMMAND sh -c
      "echo 'octave-cli or mkoctfile not found: scripts/install-deps.sh installs octave, liboctave-dev, gnuplot-nox and fonts-freefont-otf' >&2; exit 1")
  endif()
  set_tests_properties(examples.matlab_snippet PROPERTIES LABELS examples TIMEOUT 300
    FIXTURES_REQUIRED factorial_grid_file)
endif()
# tests/engine/reference_linear_loop.csv (the engine's independent reference) is what the
# independent SciPy model (tests/engine/reference/reference_model.py) computes, to its digits.
add_test(NAME engine.reference_linear_loop_regenerates
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference/check_reference_linear_loop.py
          ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference_linear_loop.csv)
set_tests_properties(engine.reference_linear_loop_regenerates PROPERTIES LABELS engine TIMEOUT 120)
# tests/engine/reference/course_clothoid_reference.csv (what Course.ClothoidPosesMatchFresnelIntegrals
# compares with) is what its generator computes from SciPy's and mpmath's Fresnel integrals.
add_test(NAME engine.course_clothoid_reference_regenerates
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference/make_course_reference.py
          --check ${CMAKE_CURRENT_SOURCE_DIR}/engine/reference/course_clothoid_reference.csv)
set_tests_properties(engine.course_clothoid_reference_regenerates PROPERTIES LABELS engine TIMEOUT 120)

# independent oracle of the Table-3 optimum: tests/analysis/thesis/reference_table3_optimum.csv
# (what Thesis.CalibrationGoldenValuesAndTheTable3Environment compares drivepop's calibration
# with) is what SciPy's optimisers find on the independent reference model, to its digits.
add_test(NAME analysis.reference_table3_optimum_regenerates
  COMMAND ${DRIVEPOP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/analysis/thesis/make_reference_table3_optimum.py
          --check ${CMAKE_CURRENT_SOURCE_DIR}/analysis/thesis/reference_table3_optimum.csv)
set_tests_properties(analysis.reference_table3_optimum_regenerates PROPERTIES LABELS analysis TIMEOUT 120)

# The Python module (python/, docs/python.md): pytest on Debian's python3 with the module as
# built (PYTHONPATH=<build>/python), one ctest test per file; examples/python/ run by
# tests/python/test_examples.py.
if(TARGET drivepop_python)
  file(GLOB DRIVEPOP_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/python)  # pytest --basetemp needs its parent
  foreach(test_file ${DRIVEPOP_PYTHON_TESTS})
    get_filename_component(name ${test_file} NAME_WE)
    string(REGEX REPLACE "^test_" "" name ${name})
    add_test(NAME python.${name}
      COMMAND ${DRIVEPOP_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file}
              --basetemp=${CMAKE_CURRENT_BINARY_DIR}/python/${name}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.${name} PROPERTIES LABELS python TIMEOUT 600
      ENVIRONMENT "PYTHONPATH=${DRIVEPOP_PYTHON_BUILD_DIR};DRIVEPOP_BINARY=$<TARGET_FILE:drivepop>;DRIVEPOP_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
  add_dependencies(drivepop_python drivepop)  # the tests compare with the command line
  # Measured Release seconds (two cores, loaded), so that ctest -j starts the long ones first.
  foreach(cost analyses=79 examples=25 sweep=12 stability=6 simulate=5 population=5 study=3)
    string(REPLACE "=" ";" pair ${cost})
    list(GET pair 0 name)
    list(GET pair 1 seconds)
    if(TEST python.${name})
      set_tests_properties(python.${name} PROPERTIES COST ${seconds})
    endif()
  endforeach()
endif()
