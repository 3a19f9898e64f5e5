# The closed loop's instantiations, one TU per chain length (see simulate_joints.hpp); the range
# is docs/model.md section 8's 1 <= n <= 6 (kMaxJoints in plant.hpp).
set(fjtune_simulate_joints)
# FJTUNE_SINGLE_JOINT_ONLY (the fuzzers' build, which never simulates an arm, and the add_subdirectory
# test's) has a stub for the arms' lengths instead.
foreach(FJTUNE_NJ RANGE 1 6)
  set(template simulate_joints.cpp.in)
  if(FJTUNE_SINGLE_JOINT_ONLY AND FJTUNE_NJ GREATER 1)
    set(template simulate_joints_fuzz.cpp.in)
  endif()
  configure_file(${template} ${CMAKE_CURRENT_BINARY_DIR}/simulate_joints_${FJTUNE_NJ}.cpp @ONLY)
  list(APPEND fjtune_simulate_joints ${CMAKE_CURRENT_BINARY_DIR}/simulate_joints_${FJTUNE_NJ}.cpp)
endforeach()
add_library(fjtune_core
  trajectory.cpp
  link_design.cpp
  arm_reference.cpp
  scenario.cpp
  simulator.cpp
  ${fjtune_simulate_joints}
  cvode.cpp
  config.cpp
  uncertainty.cpp
  batch.cpp
  sine.cpp
  bldc.cpp
)
target_link_libraries(fjtune_core PRIVATE PkgConfig::SLEEF)
# The batched loop: one TU compiled once per Highway target (hwy/foreach_target.h). No fused
# multiply-add where the scalar loop rounds twice: -ffp-contract=off (GCC's default is "fast");
# -Wno-psabi: the laws' templates, compiled for the baseline, take the lanes' vectors by reference
# and are inlined into the kernel (lanes-inl.h); GCC notes the vector ABI of their declarations.
# One TU per chain length (batch_kernel_joints.cpp.in includes batch_kernel.cpp with NJ set), so
# that the targets' copies of the loop compile in parallel.
if(FJTUNE_HAVE_HWY)
  set(fjtune_batch_kernels)
  foreach(FJTUNE_NJ RANGE 1 6)
    configure_file(batch_kernel_joints.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/batch_kernel_${FJTUNE_NJ}.cpp @ONLY)
    list(APPEND fjtune_batch_kernels ${CMAKE_CURRENT_BINARY_DIR}/batch_kernel_${FJTUNE_NJ}.cpp)
  endforeach()
  target_sources(fjtune_core PRIVATE ${fjtune_batch_kernels})
  # Every x86 target Highway 1.0 attains but SSSE3 (a CPU with SSSE3 and no SSE4.1 is from 2008 or
  # before; it would run the EMU128 copy, same bits, slower): a fifth of the kernels' compile time.
  set_source_files_properties(${fjtune_batch_kernels} PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi"
                              COMPILE_DEFINITIONS "HWY_DISABLED_TARGETS=HWY_SSSE3")
  target_compile_definitions(fjtune_core PRIVATE FJTUNE_HAVE_HWY=1)
  target_link_libraries(fjtune_core PRIVATE hwy::hwy)
endif()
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
