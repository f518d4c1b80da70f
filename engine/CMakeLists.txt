# drivepop::engine — vehicle and driver models, random processes, exact discretisation,
# the closed-loop stepper and its measures, linear stability. Depends on nothing of ours.
file(GLOB DRIVEPOP_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(drivepop_engine ${DRIVEPOP_ENGINE_SOURCES})
add_library(drivepop::engine ALIAS drivepop_engine)
set_target_properties(drivepop_engine PROPERTIES EXPORT_NAME engine OUTPUT_NAME drivepop_engine
                                                 POSITION_INDEPENDENT_CODE ON)
target_include_directories(drivepop_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(drivepop_engine PUBLIC Eigen3::Eigen Boost::random TBB::tbb
                                      PRIVATE $<BUILD_INTERFACE:drivepop_warnings>)
install(TARGETS drivepop_engine EXPORT drivepopTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
