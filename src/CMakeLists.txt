add_subdirectory(core)
add_subdirectory(report)
add_subdirectory(robustness)
add_subdirectory(cli)
