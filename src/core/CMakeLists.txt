# The closed loop's instantiations, one TU per chain length (see simulate_joints.hpp); the range
# is MODEL.md section 8's 1 <= n <= 6 (kMaxJoints in plant.hpp).
set(fjtune_simulate_joints)
foreach(FJTUNE_NJ RANGE 1 6)
  configure_file(simulate_joints.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/simulate_joints_${FJTUNE_NJ}.cpp @ONLY)
  list(APPEND fjtune_simulate_joints ${CMAKE_CURRENT_BINARY_DIR}/simulate_joints_${FJTUNE_NJ}.cpp)
endforeach()
add_library(fjtune_core
  trajectory.cpp
  scenario.cpp
  simulator.cpp
  ${fjtune_simulate_joints}
  cvode.cpp
  config.cpp
  uncertainty.cpp
)
target_include_directories(fjtune_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_library(fjtune::core ALIAS fjtune_core)
set_target_properties(fjtune_core PROPERTIES EXPORT_NAME core)
fjtune_target_options(fjtune_core)
target_compile_features(fjtune_core PUBLIC cxx_std_20)
# The generated folder holds fjtune/version.hpp (target fjtune_version), for every target above.
target_include_directories(fjtune_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${FJTUNE_GENERATED_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
add_dependencies(fjtune_core fjtune_version)
target_link_libraries(fjtune_core
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense
          tomlplusplus::tomlplusplus fmt::fmt)
