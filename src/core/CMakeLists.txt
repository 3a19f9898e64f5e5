add_library(fjtune_core
  trajectory.cpp
  scenario.cpp
  simulator.cpp
  cvode.cpp
  config.cpp
  uncertainty.cpp
)
add_library(fjtune::core ALIAS fjtune_core)
target_include_directories(fjtune_core PUBLIC
  ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(fjtune_core
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense
          tomlplusplus::tomlplusplus fmt::fmt)
