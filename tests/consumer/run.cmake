# ctest Install.ExternalConsumerFindsAndRunsFjtune: installs the build into a temporary prefix,
# builds tests/consumer against it with find_package(fjtune) and runs it.
# With -DPYTHON=interpreter -DPYTHON_DIR=lib/python3.X/..., also imports the installed module.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=... -DCXX=... [-DPYTHON=... -DPYTHON_DIR=...] -P run.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f bin/fjtune share/bash-completion/completions/fjtune include/fjtune/simulator.hpp include/fjtune/version.hpp
          include/fjtune/tuning/tuner.hpp include/fjtune/robustness/robustness.hpp include/fjtune/report/results.hpp)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "cmake --install did not install ${f}")
  endif()
endforeach()
run(${prefix}/bin/fjtune --version)
message(STATUS "installed: ${last_output}")
run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/app)
message(STATUS "app: ${last_output}")
run(${WORK_DIR}/build/app_all)
message(STATUS "app_all: ${last_output}")
if(PYTHON)
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_DIR} PYTHONDONTWRITEBYTECODE=1 ${PYTHON}
      ${CMAKE_CURRENT_LIST_DIR}/check_module.py)
  message(STATUS "python: ${last_output}")
endif()
file(REMOVE_RECURSE ${WORK_DIR})
