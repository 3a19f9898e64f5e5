# Linear analysis of the sampled loop (docs/model.md section 10): linearisation by AutoDiff, zero-order
# hold, the controllers' linear parts, margins and frequency responses.
add_library(fjtune_analysis linearise.cpp controllers_linear.cpp margins.cpp loop_response.cpp)
# The frequency-response kernel's instruction-set copies give the same bits: no fused multiply-add.
# -fno-trapping-math lets its lanes' divisions vectorise (FP exceptions are masked: the same values);
# -Wno-psabi: its vector helper is inline in one TU, no ABI crosses it.
set_source_files_properties(loop_response.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-trapping-math;-Wno-psabi")
add_library(fjtune::analysis ALIAS fjtune_analysis)
set_target_properties(fjtune_analysis PROPERTIES EXPORT_NAME analysis)
fjtune_target_options(fjtune_analysis)
target_link_libraries(fjtune_analysis PUBLIC fjtune_core PRIVATE fmt::fmt)
