# drivepop::analysis — configuration, the HDF5 layer, simulate/sweep runners, the thesis
# pipeline and stability maps. Depends on drivepop::engine and drivepop::population.
file(GLOB DRIVEPOP_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
add_library(drivepop_analysis ${DRIVEPOP_ANALYSIS_SOURCES})
add_library(drivepop::analysis ALIAS drivepop_analysis)
set_target_properties(drivepop_analysis PROPERTIES EXPORT_NAME analysis
                      OUTPUT_NAME drivepop_analysis POSITION_INDEPENDENT_CODE ON)
target_include_directories(drivepop_analysis PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(drivepop_analysis PRIVATE DRIVEPOP_VERSION="${PROJECT_VERSION}")
target_link_libraries(drivepop_analysis PUBLIC drivepop_engine drivepop_population HDF5::HDF5 hdf5::hdf5_hl TBB::tbb
                      tomlplusplus::tomlplusplus PRIVATE drivepop_support pugixml::pugixml
                      $<BUILD_INTERFACE:drivepop_warnings>)
if(DRIVEPOP_MPI)
  # The C API only: OpenMPI's deprecated C++ bindings (pulled in by mpi.h) are not linked.
  target_compile_definitions(drivepop_analysis PUBLIC DRIVEPOP_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(drivepop_analysis PUBLIC MPI::MPI_C)
endif()
install(TARGETS drivepop_analysis EXPORT drivepopTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
