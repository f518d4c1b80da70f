# A separate project using the installed drivepop package.
cmake_minimum_required(VERSION 3.25)
project(drivepop_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(drivepop 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE drivepop::engine drivepop::population drivepop::analysis)
