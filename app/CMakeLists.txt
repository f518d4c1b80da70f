# The drivepop command line: parses, validates, calls the libraries, turns errors into exit codes.
file(GLOB DRIVEPOP_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(drivepop ${DRIVEPOP_APP_SOURCES})
target_link_libraries(drivepop PRIVATE drivepop_analysis drivepop_population drivepop_engine
                      drivepop_support CLI11::CLI11 tomlplusplus::tomlplusplus drivepop_warnings)
target_compile_definitions(drivepop PRIVATE DRIVEPOP_VERSION="${PROJECT_VERSION}")
install(TARGETS drivepop EXPORT drivepopTargets)
