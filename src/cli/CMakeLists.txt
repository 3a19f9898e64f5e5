# The commands as a library (the tests call them too), and the thin executable.
add_library(fjtune_cli analyze.cpp simulate.cpp tune.cpp identify.cpp robustness.cpp study.cpp config_cmd.cpp ranks.cpp inputs.cpp)
fjtune_target_options(fjtune_cli)
target_include_directories(fjtune_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(fjtune_cli fjtune_version)  # simulate.cpp includes fjtune/version.hpp
target_link_libraries(fjtune_cli PUBLIC fjtune_core fjtune_report fjtune_tuning fjtune_identification fjtune_robustness fjtune_analysis fjtune_study
                      PRIVATE fmt::fmt)
add_executable(fjtune main.cpp mpi.cpp)
fjtune_target_options(fjtune)
if(FJTUNE_HAVE_MPI)
  target_compile_definitions(fjtune PRIVATE FJTUNE_HAVE_MPI=1)
  target_link_libraries(fjtune PRIVATE MPI::MPI_C)
endif()
add_dependencies(fjtune fjtune_version)
find_package(glog REQUIRED)  # the executable sets glog flags (Ceres logs through it)
target_link_libraries(fjtune PRIVATE fjtune_cli CLI11::CLI11 fmt::fmt glog::glog)
set_target_properties(fjtune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
