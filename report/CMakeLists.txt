# Reports: output folders with staged writes, CSV/JSON, gains.json, figures, HTML, and what each
# command writes and prints (tune, identify, robustness).
add_library(fjtune_report src/output.cpp src/results.cpp src/gains_file.cpp src/html.cpp src/analysis_report.cpp
            src/tune_report.cpp src/identify_report.cpp src/robustness_report.cpp)
add_library(fjtune::report ALIAS fjtune_report)
set_target_properties(fjtune_report PROPERTIES EXPORT_NAME report)
fjtune_target_options(fjtune_report)
target_include_directories(fjtune_report PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
add_dependencies(fjtune_report fjtune_version)  # src/results.cpp includes fjtune/version.hpp
# md4c (Debian libmd4c-dev, libmd4c-html0-dev) turns the reports' Markdown into HTML. Its Debian
# CMake package points at the wrong prefix, so it is found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MD4C_HTML REQUIRED IMPORTED_TARGET md4c-html)
target_link_libraries(fjtune_report PUBLIC fjtune_core fjtune_analysis fjtune_tuning fjtune_identification fjtune_robustness nlohmann_json::nlohmann_json PRIVATE fmt::fmt PkgConfig::MD4C_HTML)
