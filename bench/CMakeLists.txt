add_executable(fjtune_bench bench_simulate.cpp bench_tune.cpp bench_identify.cpp)
target_link_libraries(fjtune_bench PRIVATE fjtune_core fjtune_tuning fjtune_identification fjtune_report benchmark::benchmark_main)
target_compile_definitions(fjtune_bench PRIVATE FJTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
