# The drivepop command line: parses, validates, calls the libraries, turns errors into exit codes.
# Its code is an object library, linked into drivepop and, in a test build, into the test-only
# drivepop_testing (tests/app/testing_seams.cpp), the same program with the library's test
# seams set.
file(GLOB DRIVEPOP_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(DRIVEPOP_APP_LIBRARIES drivepop_analysis drivepop_population drivepop_engine
    drivepop_support CLI11::CLI11 tomlplusplus::tomlplusplus)
add_library(drivepop_app_objects OBJECT ${DRIVEPOP_APP_SOURCES})
target_link_libraries(drivepop_app_objects PRIVATE ${DRIVEPOP_APP_LIBRARIES} drivepop_warnings)
target_compile_definitions(drivepop_app_objects PRIVATE DRIVEPOP_VERSION="${PROJECT_VERSION}")
add_executable(drivepop $<TARGET_OBJECTS:drivepop_app_objects>)
target_link_libraries(drivepop PRIVATE ${DRIVEPOP_APP_LIBRARIES} drivepop_warnings)
install(TARGETS drivepop EXPORT drivepopTargets)
