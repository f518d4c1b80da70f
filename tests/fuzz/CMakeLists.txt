# libFuzzer targets (clang only: -DDRIVEPOP_FUZZ=ON with CMAKE_CXX_COMPILER=clang++-14). The
# libraries are built with -fsanitize=address,undefined, the parsers' units also with
# -fsanitize=fuzzer-no-link (top-level CMakeLists);
# each target links libFuzzer's main. scripts/fuzz.sh runs them on tests/fuzz/corpus/<name>.
foreach(name config driver_csv subjects_csv model_file)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE drivepop_analysis drivepop_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
