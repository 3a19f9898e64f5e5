cmake_minimum_required(VERSION 3.25)
project(fjtune VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(PROJECT_IS_TOP_LEVEL)
  include(CTest)  # defines BUILD_TESTING
endif()
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial sunlinsoldense sunmatrixdense)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
# SLEEF (libsleef-dev): the model's sine (include/fjtune/sine.hpp), deterministic across
# instruction sets, so that the scalar loop and every lane of the batched one agree bit for bit.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef)
# Highway (libhwy-dev): the batched simulation's portable SIMD with run-time dispatch and its
# vector sin (include/fjtune/batch.hpp). Optional: without it simulate_many() runs every
# scenario through the scalar simulate(); FJTUNE_REQUIRE_HWY (CI) makes it an error.
option(FJTUNE_REQUIRE_HWY "Fail the configuration when Highway (libhwy-dev) is missing" OFF)
if(FJTUNE_REQUIRE_HWY)
  find_package(hwy 1.0 CONFIG REQUIRED)
else()
  find_package(hwy 1.0 CONFIG QUIET)
endif()
set(FJTUNE_HAVE_HWY ${hwy_FOUND})
# The instrumented builds (make check's sanitizers, the fuzzers) leave the batched kernel out: its
# five instrumented copies take many minutes to compile (clang 14 under ASan + UBSan did not finish
# one in 5 min). The release build, which CI tests too, runs it; these run simulate_many's scalar path.
if(FJTUNE_SANITIZE OR FJTUNE_FUZZ)
  set(FJTUNE_HAVE_HWY OFF)
endif()
message(STATUS "fjtune: batched simulation with Highway: ${FJTUNE_HAVE_HWY}")
# MPI (libopenmpi-dev): `mpirun -np K fjtune robustness|tune --robust` across processes and machines
# (src/cli/mpi.hpp). Optional, and only the fjtune executable links it: the libraries see
# fjtune/ranks.hpp alone. The instrumented builds leave it out (MPI's own allocations are not ours).
option(FJTUNE_MPI "Build the fjtune executable with MPI when an MPI library is found" ON)
set(FJTUNE_HAVE_MPI OFF)
if(FJTUNE_MPI AND NOT FJTUNE_SANITIZE AND NOT FJTUNE_FUZZ)
  find_package(MPI COMPONENTS C QUIET)
  set(FJTUNE_HAVE_MPI ${MPI_C_FOUND})
endif()
message(STATUS "fjtune: MPI (mpirun -np K fjtune robustness | tune --robust): ${FJTUNE_HAVE_MPI}")

option(FJTUNE_WERROR "Treat compiler warnings as errors (on in CI: .ci/run)" OFF)
# make check also builds everything under AddressSanitizer and UndefinedBehaviorSanitizer
# (build-asan/); any report aborts the test that triggered it.
option(FJTUNE_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# libFuzzer targets (clang): make fuzz.
option(FJTUNE_FUZZ "Build the libFuzzer targets (tests/fuzz), instrumented; needs clang" OFF)
option(FJTUNE_BUILD_BENCH "Build the Google Benchmark suite" ${PROJECT_IS_TOP_LEVEL})
option(FJTUNE_PYTHON "Build the Python module (pybind11) when Python's development headers are found" ON)
# A build-system check's build (the fuzzers', the add_subdirectory test's): simulate() of an arm is a
# stub that throws, and the arm's five loop instantiations, most of core's compile time, are left out.
option(FJTUNE_SINGLE_JOINT_ONLY "Leave the arm's loop out of fjtune_core (simulate() refuses an arm); for build checks" ${FJTUNE_FUZZ})
if(FJTUNE_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FJTUNE_FUZZ needs clang: configure with CC=clang CXX=clang++")
endif()

# The flags of fjtune's own targets (never global, so that a project adding fjtune with
# add_subdirectory keeps its own): warnings, position-independent code (the static libraries
# go into the Python module), and the sanitizer or fuzzer instrumentation of those builds.
function(fjtune_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${FJTUNE_WERROR}>:-Werror>
                         # g++ 12 warns of a memcpy overlap inside std::string's own operator+ at -O2
                         # (a false positive of its -Wrestrict, GCC bug 105329): not ours to fix.
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(FJTUNE_SANITIZE)
    # -fsanitize changes what g++ 12 can prove initialised: it reports -Wmaybe-uninitialized inside
    # libstdc++'s own std::regex and std::function (GCC's manual warns of false positives under the
    # sanitizers; the release build, which keeps the warning, is the one that judges our code).
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                           $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(FJTUNE_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                           -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# The version every output folder records, fjtune/version.hpp, is written at build time (git
# describe of the tree being built), and rewritten only when it changes.
set(FJTUNE_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)
add_custom_target(fjtune_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DPROJECT_VERSION=${PROJECT_VERSION}
          -DINPUT=${PROJECT_SOURCE_DIR}/include/fjtune/version.hpp.in
          -DOUTPUT=${FJTUNE_GENERATED_DIR}/fjtune/version.hpp
          -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${FJTUNE_GENERATED_DIR}/fjtune/version.hpp
  COMMENT "fjtune version header (git describe)"
  VERBATIM)

add_subdirectory(src)
add_subdirectory(tuning)
add_subdirectory(identification)
add_subdirectory(robustness)
add_subdirectory(report)
add_subdirectory(study)

if(FJTUNE_PYTHON)
  add_subdirectory(python)
endif()
if(BUILD_TESTING AND PROJECT_IS_TOP_LEVEL)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FJTUNE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(FJTUNE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Installation: the executable, the libraries with their headers, the CMake package
# (find_package(fjtune): fjtune::core, ::tuning, ::identification, ::robustness, ::report, ::study),
# the bash completion and the license.
install(TARGETS fjtune_core fjtune_analysis fjtune_tuning fjtune_log fjtune_identification fjtune_robustness fjtune_report fjtune_study
        EXPORT fjtuneTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS fjtune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(dir include tuning/include identification/include robustness/include report/include study/include)
  install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(FILES ${FJTUNE_GENERATED_DIR}/fjtune/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fjtune)
set(FJTUNE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/fjtune)
install(EXPORT fjtuneTargets NAMESPACE fjtune:: DESTINATION ${FJTUNE_CMAKE_DIR})
configure_package_config_file(cmake/fjtuneConfig.cmake.in ${PROJECT_BINARY_DIR}/fjtuneConfig.cmake
                              INSTALL_DESTINATION ${FJTUNE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/fjtuneConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/fjtuneConfig.cmake ${PROJECT_BINARY_DIR}/fjtuneConfigVersion.cmake
        DESTINATION ${FJTUNE_CMAKE_DIR})
install(FILES scripts/fjtune-completion.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME fjtune)
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
