add_library(fjtune_report output.cpp results.cpp gains_file.cpp html.cpp analysis_report.cpp)
add_library(fjtune::report ALIAS fjtune_report)
target_link_libraries(fjtune_report PUBLIC fjtune_core fjtune_analysis nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
