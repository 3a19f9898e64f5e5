# Reports: output folders with staged writes, CSV/JSON, gains.json, figures, HTML.
add_library(fjtune_report src/output.cpp src/results.cpp src/gains_file.cpp src/html.cpp)
add_library(fjtune::report ALIAS fjtune_report)
target_include_directories(fjtune_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(fjtune_report PUBLIC fjtune_core nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
