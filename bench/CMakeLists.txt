add_executable(fjtune_bench bench_simulate.cpp)
target_link_libraries(fjtune_bench PRIVATE fjtune_core benchmark::benchmark)
