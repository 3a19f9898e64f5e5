add_subdirectory(core)
add_subdirectory(analysis)
add_subdirectory(cli)
