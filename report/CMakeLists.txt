# Reports: output folders with staged writes, CSV/JSON, gains.json, figures, HTML.
add_library(fjtune_report src/output.cpp src/results.cpp src/gains_file.cpp src/html.cpp)
add_library(fjtune::report ALIAS fjtune_report)
set_target_properties(fjtune_report PROPERTIES EXPORT_NAME report)
fjtune_target_options(fjtune_report)
target_include_directories(fjtune_report PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
add_dependencies(fjtune_report fjtune_version)  # src/results.cpp includes fjtune/version.hpp
target_link_libraries(fjtune_report PUBLIC fjtune_core nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
