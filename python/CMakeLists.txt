# The Python module `drivepop` (docs/python.md): a pybind11 extension, drivepop._core, beside a
# pure-Python package, laid out in the build tree as <build>/python/drivepop/ so that
# `PYTHONPATH=<build>/python /usr/bin/python3` imports it, and installed with
# `cmake --install <build> --component python` into the interpreter's site-packages under the
# install prefix (/usr/local/lib/python3.11/dist-packages with Debian's python3 and the
# default prefix; scripts/run.sh does it). A door like app/: it includes the libraries, they
# never include it.
#
# The interpreter is Debian's /usr/bin/python3 unless Python_EXECUTABLE says otherwise (a
# pyenv python3 may come first on PATH). Not built in sanitizer builds: the extension would
# need its sanitizer runtime preloaded into an uninstrumented interpreter.
if(DRIVEPOP_SANITIZE OR DRIVEPOP_SANITIZE_THREAD)
  message(STATUS "drivepop: the Python module is not built in sanitizer builds")
  return()
endif()
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "drivepop: the Python module is not built (needs Python headers and pybind11: "
                 "python3-dev, pybind11-dev, scripts/install-deps.sh)")
  return()
endif()
message(STATUS "drivepop: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), "
               "pybind11 ${pybind11_VERSION}")

set(DRIVEPOP_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/drivepop)
file(GLOB DRIVEPOP_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(drivepop_python NO_EXTRAS ${DRIVEPOP_PYTHON_SOURCES})
set_target_properties(drivepop_python PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${DRIVEPOP_PYTHON_PACKAGE_DIR})
target_link_libraries(drivepop_python PRIVATE drivepop_analysis drivepop_population
                      drivepop_engine drivepop_warnings)
target_compile_definitions(drivepop_python PRIVATE DRIVEPOP_VERSION="${PROJECT_VERSION}")

# The pure-Python part, copied beside the extension at every build (a changed .py is copied).
file(GLOB DRIVEPOP_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/drivepop/*)
set(copied "")
foreach(f ${DRIVEPOP_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${DRIVEPOP_PYTHON_PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${DRIVEPOP_PYTHON_PACKAGE_DIR}/${name}
    DEPENDS ${f} VERBATIM)
  list(APPEND copied ${DRIVEPOP_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(drivepop_python_files ALL DEPENDS ${copied})
add_dependencies(drivepop_python drivepop_python_files)

# site-packages relative to the install prefix: Debian's python3 reads
# <prefix>/lib/python3.X/dist-packages for /usr/local (its posix_local scheme), others
# their posix_prefix scheme's site-packages.
execute_process(
  COMMAND ${Python_EXECUTABLE} -c
    "import sysconfig as s, sys; v='%d.%d' % sys.version_info[:2]; print('lib/python%s/dist-packages' % v if 'posix_local' in s.get_scheme_names() else s.get_path('platlib', 'posix_prefix', vars={'platbase': '', 'base': ''}).lstrip('/'))"
  OUTPUT_VARIABLE DRIVEPOP_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
set(DRIVEPOP_PYTHON_INSTALL_DIR ${DRIVEPOP_PYTHON_SITE} CACHE STRING
    "Where `cmake --install` puts the drivepop package, relative to the prefix")
install(TARGETS drivepop_python LIBRARY DESTINATION ${DRIVEPOP_PYTHON_INSTALL_DIR}/drivepop
        COMPONENT python EXCLUDE_FROM_ALL)
install(FILES ${DRIVEPOP_PYTHON_FILES} DESTINATION ${DRIVEPOP_PYTHON_INSTALL_DIR}/drivepop
        COMPONENT python EXCLUDE_FROM_ALL)
set(DRIVEPOP_PYTHON_BUILD_DIR ${CMAKE_CURRENT_BINARY_DIR} PARENT_SCOPE)
set(DRIVEPOP_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)
