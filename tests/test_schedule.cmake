# Included by ctest after the GoogleTest discovery files (tests/CMakeLists.txt): the scheduling
# and stage properties of the slow discovered tests. Seconds are Release wall times on the
# two-core machine (`ctest -j2`, docs/development.md); COST starts the longest first, so that
# `ctest -j2` in a fresh build does not end on one long test. The label `slow_in_sanitizers`
# marks tests that the sanitizer stages leave out because the same code runs under the
# sanitizers in a faster test (named beside each); the release and mpi stages run them all.
# A test of a built executable that is missing here (renamed or removed) is reported by ctest
# as an error; the executables' paths come from test_schedule_paths.cmake (generated), and a
# build that leaves an executable out (the mpi stage's) skips its tests.
# drivepop_schedule(EXE NAME COST [LABEL]): with LABEL (the test's folder label), the test
# is also labelled slow_in_sanitizers.
function(drivepop_schedule exe name cost)
  if(NOT EXISTS "${exe}")
    return()
  endif()
  if(ARGC GREATER 3)
    set_tests_properties("${name}" PROPERTIES COST ${cost} LABELS "${ARGV3};slow_in_sanitizers")
  else()
    set_tests_properties("${name}" PROPERTIES COST ${cost})
  endif()
endfunction()

# Repeated Monte Carlo searches of calibrate_joint; under the sanitizers:
# ThesisJoint.MonteCarloObjectiveIsReproducibleAndNearTheClosure, CalibrateCli.*.
drivepop_schedule(${analysis_tests} ThesisJoint.RecoversKnownParametersFromSyntheticTables 34 analysis)
drivepop_schedule(${analysis_tests} ThesisJoint.AMisSpecifiedGustSpectrumFitsSyntheticTablesWorse 21 analysis)
# The Table-3 calibration's grid and Nelder-Mead; under the sanitizers:
# CalibrateCli.QuickTable3FitReproducesTheTable3Calibration.
drivepop_schedule(${analysis_tests} Thesis.CalibrationGoldenValuesAndTheTable3Environment 25 analysis)

drivepop_schedule(${app_tests} Reproduce.WritesTheDesignLayoutAndTheReport 38)
drivepop_schedule(${app_tests} SweepCli.SweepKilledAtSeveralPointsAndResumedEqualsTheUninterruptedOne 36)
drivepop_schedule(${app_tests} SweepTorture.KilledAtManyMomentsItResumesToTheSameBits 20)
drivepop_schedule(${app_tests} CalibrateCli.QuickTable3FitReproducesTheTable3Calibration 7.5)
drivepop_schedule(${app_tests} MalformedInput.EachIsRefusedByNameWithItsStatusAndNoOutput 6)
drivepop_schedule(${analysis_tests} Thesis.EngineDefaultsAreTheAdoptedJointEnvironment 7)
drivepop_schedule(${engine_tests} LimitCycle.TableFourTwoGateDriversOscillateAsPredicted 4.3)
drivepop_schedule(${engine_tests} Stepper.MonteCarloMeanSquaresMatchLyapunov 4)
drivepop_schedule(${engine_tests} LimitCycle.TwoGateMissIsTheYawGatesNonSinusoidalInput 3.1)
drivepop_schedule(${population_tests} Predictive.SkewedTruthTheRightFamilyBeatsAWrongOne 3)
drivepop_schedule(${app_tests} CalibrateCli.AtDefaultsEvaluatesTheEngineDefaultsWithoutAFit 2.7)
drivepop_schedule(${analysis_tests} SensitivityStudy.RunOutputsCarryTheirNoiseAndStopAsConfigured 2.7)
drivepop_schedule(${analysis_tests} Thesis.Phase2InTheDefaultEnvironment 2.6)
drivepop_schedule(${analysis_tests} SensitivityStudy.StabilityOutputsIgnoreTheGustAndObeyTheCrossCheck 2.2)
drivepop_schedule(${app_tests} SweepCli.InterruptLeavesAValidIncompletePartFileAndExits130 2.1)

# The mpi stage's executable (scripts/test-mpi.sh runs it with ctest -j2): its six long tests
# spend most of their time waiting on mpirun, the file's progress and the test-only I/O delay,
# so two at a time nearly halves the stage's test time. The stop that must be honoured within a
# second runs alone (RUN_SERIAL), so that no other test's ranks share its two cores.
drivepop_schedule("${mpi_tests}" mpi.SweepMpi.KilledAtManyMomentsTwoRanksResumeToTheSameBits 15)
drivepop_schedule("${mpi_tests}" mpi.SweepTorture.KilledAtManyMomentsItResumesToTheSameBits 12)
drivepop_schedule("${mpi_tests}" mpi.SweepCli.SweepKilledAtSeveralPointsAndResumedEqualsTheUninterruptedOne 11)
drivepop_schedule("${mpi_tests}" mpi.SweepMpi.KilledDistributedSweepResumesToTheSameBits 7.5)
drivepop_schedule("${mpi_tests}" mpi.SweepMpi.RanksWriteTheSameBitsAsTheSerialSweep 5.2)
drivepop_schedule("${mpi_tests}" mpi.SweepMpi.SigtermWhileFinishingIsHonouredWithinASecond 15)
if(EXISTS "${mpi_tests}")
  set_tests_properties(mpi.SweepMpi.SigtermWhileFinishingIsHonouredWithinASecond PROPERTIES
                       RUN_SERIAL ON)
endif()
# The same tests in a whole MPI build (the test command's release stage), where the app
# executable runs them with mpirun; a build without MPI skips them at once.
if(mpi_build)
  drivepop_schedule(${app_tests} SweepMpi.SigtermWhileFinishingIsHonouredWithinASecond 15)
  drivepop_schedule(${app_tests} SweepMpi.KilledAtManyMomentsTwoRanksResumeToTheSameBits 13)
  drivepop_schedule(${app_tests} SweepMpi.KilledDistributedSweepResumesToTheSameBits 7.5)
  drivepop_schedule(${app_tests} SweepMpi.RanksWriteTheSameBitsAsTheSerialSweep 5.2)
  if(EXISTS "${app_tests}")
    set_tests_properties(SweepMpi.SigtermWhileFinishingIsHonouredWithinASecond PROPERTIES
                         RUN_SERIAL ON)
  endif()
endif()
