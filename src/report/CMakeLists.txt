add_library(fjtune_report output.cpp results.cpp gains_file.cpp html.cpp)
add_library(fjtune::report ALIAS fjtune_report)
# md4c (Debian libmd4c-dev, libmd4c-html0-dev) turns the reports' Markdown into HTML. Its Debian
# CMake package points at the wrong prefix, so it is found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MD4C_HTML REQUIRED IMPORTED_TARGET md4c-html)
target_link_libraries(fjtune_report PUBLIC fjtune_core nlohmann_json::nlohmann_json PRIVATE fmt::fmt PkgConfig::MD4C_HTML)
