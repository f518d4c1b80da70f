# Runs one example study at small size and renders its maps, then checks the PNGs
# (tests/examples/check_pngs.py). Arguments: -DDRIVEPOP=<binary> -DPYTHON=<python3 with h5py and
# matplotlib> -DEXAMPLE=<examples/x.toml> -DPLOT=<examples/plot_stability_maps.py>
# -DCHECK=<check_pngs.py> -DWORK_DIR=<scratch>.
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
execute_process(
  COMMAND "${DRIVEPOP}" sweep "${EXAMPLE}" --quiet --n 24 --replicates 1 --warmup 5 --duration 20 --force
          --out "${WORK_DIR}/results.h5"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "drivepop sweep ${EXAMPLE} failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "${out}")
execute_process(
  COMMAND "${PYTHON}" "${PLOT}" "${WORK_DIR}/results.h5" --outdir "${WORK_DIR}/maps"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "plotting failed (${rc}):\n${out}\n${err}")
endif()
execute_process(
  COMMAND "${PYTHON}" "${CHECK}" "${WORK_DIR}/results.h5" "${WORK_DIR}/maps"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "PNG check failed (${rc}):\n${out}\n${err}")
endif()
