# A project outside fjtune, as a user writes it: find_package(fjtune) and its targets.
cmake_minimum_required(VERSION 3.25)
project(fjtune_consumer LANGUAGES CXX)
find_package(fjtune 0.1 REQUIRED)
add_executable(app app.cpp)
target_link_libraries(app PRIVATE fjtune::core)
add_executable(app_all app_all.cpp)
target_link_libraries(app_all PRIVATE fjtune::core fjtune::tuning fjtune::identification fjtune::robustness fjtune::report)
