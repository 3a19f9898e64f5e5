add_executable(fjtune main.cpp simulate.cpp tune.cpp identify.cpp study.cpp config_cmd.cpp)
target_link_libraries(fjtune PRIVATE fjtune_core fjtune_report fjtune_tuning fjtune_identification CLI11::CLI11 fmt::fmt)
set_target_properties(fjtune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
