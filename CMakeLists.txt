cmake_minimum_required(VERSION 3.25)
project(fjtune VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(CTest)  # defines BUILD_TESTING

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial sunlinsoldense sunmatrixdense)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)

# make test also builds everything under AddressSanitizer and UndefinedBehaviorSanitizer
# (build-asan/); any report aborts the test that triggered it.
option(FJTUNE_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# libFuzzer targets (clang): make fuzz.
option(FJTUNE_FUZZ "Build the libFuzzer targets (tests/fuzz), instrumented; needs clang" OFF)
if(FJTUNE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FJTUNE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FJTUNE_FUZZ needs clang: configure with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Where the executable finds nothing at run time but its own version.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE FJTUNE_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT FJTUNE_GIT_DESCRIBE)
  set(FJTUNE_GIT_DESCRIBE "unknown")
endif()
configure_file(include/fjtune/version.hpp.in ${CMAKE_BINARY_DIR}/generated/fjtune/version.hpp @ONLY)

add_subdirectory(src)
add_subdirectory(tuning)
add_subdirectory(identification)
add_subdirectory(robustness)
add_subdirectory(report)

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FJTUNE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

option(FJTUNE_BUILD_BENCH "Build the Google Benchmark suite" ON)
if(FJTUNE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
