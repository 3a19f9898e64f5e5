# Linear analysis of the sampled loop (docs/model.md section 10): linearisation by AutoDiff, zero-order
# hold, the controllers' linear parts, margins and frequency responses.
add_library(fjtune_analysis linearise.cpp controllers_linear.cpp margins.cpp)
add_library(fjtune::analysis ALIAS fjtune_analysis)
set_target_properties(fjtune_analysis PROPERTIES EXPORT_NAME analysis)
fjtune_target_options(fjtune_analysis)
target_link_libraries(fjtune_analysis PUBLIC fjtune_core PRIVATE fmt::fmt)
