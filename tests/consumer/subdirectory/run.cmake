# ctest Install.AddSubdirectoryBuildsTheReportLibrary: configures tests/consumer/subdirectory,
# which adds the fjtune source tree with add_subdirectory, builds its executable and runs it.
#   cmake -DFJTUNE_SOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=... -DCXX=... -P run.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(launcher "")
find_program(ccache ccache)
if(ccache)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${ccache})
endif()
# No build type (no optimisation, no debug information): what is tested is that the tree configures,
# compiles and links inside another project; at -O2 this second build of core took 6 to 10 minutes
# of make check. Without Highway: the batched kernel's six TUs (every SIMD target's copy of the
# loop) are the main build's, tested there; here simulate_many() takes its scalar path. And with
# FJTUNE_SINGLE_JOINT_ONLY: the arm's five loop instantiations (about 20 s each even at -O0) are
# left out; the app simulates one joint.
run(${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK_DIR} -G ${GENERATOR} -DCMAKE_BUILD_TYPE=
    -DCMAKE_CXX_COMPILER=${CXX} -DFJTUNE_SOURCE_DIR=${FJTUNE_SOURCE_DIR} -DCMAKE_DISABLE_FIND_PACKAGE_hwy=TRUE
    -DFJTUNE_SINGLE_JOINT_ONLY=ON ${launcher})
run(${CMAKE_COMMAND} --build ${WORK_DIR} --target app_report -j 2)
run(${WORK_DIR}/app_report)
message(STATUS "app_report: ${last_output}")
file(REMOVE_RECURSE ${WORK_DIR})
