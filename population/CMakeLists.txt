# drivepop::population — the thesis's subject data, marginal fitting, copula, synthetic-driver
# sampling and population files. Depends on drivepop::engine (the Driver description).
file(GLOB DRIVEPOP_POPULATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The thesis tables (data/carson1975/*.csv) are compiled into the library so the binary runs
# from any directory; the CSV files stay the single source.
set(DRIVEPOP_DATA_DIR ${PROJECT_SOURCE_DIR}/data/carson1975)
file(GLOB DRIVEPOP_DATA_FILES CONFIGURE_DEPENDS ${DRIVEPOP_DATA_DIR}/*.csv)
set(DRIVEPOP_EMBED_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded_tables.cpp)
add_custom_command(OUTPUT ${DRIVEPOP_EMBED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${DRIVEPOP_EMBED_CPP} -DDATA_DIR=${DRIVEPOP_DATA_DIR}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_tables.cmake
  DEPENDS ${DRIVEPOP_DATA_FILES} ${PROJECT_SOURCE_DIR}/cmake/embed_tables.cmake
  COMMENT "Embedding data/carson1975 tables")

add_library(drivepop_population ${DRIVEPOP_POPULATION_SOURCES} ${DRIVEPOP_EMBED_CPP})
add_library(drivepop::population ALIAS drivepop_population)
set_target_properties(drivepop_population PROPERTIES EXPORT_NAME population
                      OUTPUT_NAME drivepop_population POSITION_INDEPENDENT_CODE ON)
target_include_directories(drivepop_population PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(drivepop_population PUBLIC drivepop_engine Eigen3::Eigen Boost::random
                      PRIVATE drivepop_support tomlplusplus::tomlplusplus
                      $<BUILD_INTERFACE:drivepop_warnings>)
install(TARGETS drivepop_population EXPORT drivepopTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
