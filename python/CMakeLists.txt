# The Python module `fjtune` (pybind11): simulate, tune, identify, robustness over the libraries.
# Built when Python's development headers, NumPy and pybind11 are found (FJTUNE_PYTHON=OFF skips it).
# The interpreter: Python3_EXECUTABLE if given, else the first python3 that imports NumPy, on PATH
# (a venv, pyenv) or the system's.
if(NOT Python3_EXECUTABLE)
  find_program(FJTUNE_PATH_PYTHON3 python3)
  foreach(candidate ${FJTUNE_PATH_PYTHON3} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "import numpy" RESULT_VARIABLE numpy_missing OUTPUT_QUIET ERROR_QUIET)
    if(numpy_missing EQUAL 0)
      set(Python3_EXECUTABLE ${candidate} CACHE FILEPATH "The Python interpreter of the fjtune module (with NumPy)")
      break()
    endif()
  endforeach()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)  # after Python3: pybind11 then uses the same interpreter
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "fjtune: Python module not built (needs python3-dev, python3-numpy and pybind11-dev)")
  return()
endif()
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)  # no LTO over the static libraries: a faster link, same code
pybind11_add_module(fjtune_python module.cpp)
set_target_properties(fjtune_python PROPERTIES OUTPUT_NAME fjtune)
fjtune_target_options(fjtune_python)
target_link_libraries(fjtune_python PRIVATE fjtune_cli fjtune_core fjtune_report fjtune_tuning fjtune_identification
                      fjtune_robustness fmt::fmt)
# lib/python3.X/site-packages (dist-packages on Debian, whose python reads /usr/local/lib/python3.X/dist-packages).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sys; print('dist-packages' if any(p.endswith('dist-packages') for p in sys.path) else 'site-packages')"
                OUTPUT_VARIABLE FJTUNE_PYTHON_PACKAGES OUTPUT_STRIP_TRAILING_WHITESPACE)
set(FJTUNE_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${FJTUNE_PYTHON_PACKAGES}
    CACHE STRING "Where cmake --install puts the Python module, relative to the prefix")
install(TARGETS fjtune_python LIBRARY DESTINATION ${FJTUNE_PYTHON_INSTALL_DIR})
set(Python3_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
# The type stubs beside the module (IDEs and mypy read fjtune.pyi), in the build tree and installed.
configure_file(fjtune.pyi ${CMAKE_CURRENT_BINARY_DIR}/fjtune.pyi COPYONLY)
install(FILES fjtune.pyi DESTINATION ${FJTUNE_PYTHON_INSTALL_DIR})
