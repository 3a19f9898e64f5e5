# The study (fjtune study): its analysis (comparison.hpp), its contest (contest.hpp) and its report
# (study.hpp), over the tuning, identification, robustness and report libraries.
add_library(fjtune_study src/comparison.cpp src/contest.cpp src/study.cpp)
add_library(fjtune::study ALIAS fjtune_study)
set_target_properties(fjtune_study PROPERTIES EXPORT_NAME study)
fjtune_target_options(fjtune_study)
target_include_directories(fjtune_study PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(fjtune_study PUBLIC fjtune_core fjtune_tuning fjtune_robustness fjtune_identification fjtune_report
                      PRIVATE fmt::fmt)
# The study's identification experiment is configs/experiment.toml, embedded so that the
# executable runs from any folder.
file(READ ${PROJECT_SOURCE_DIR}/configs/experiment.toml FJTUNE_EXPERIMENT_TOML)
configure_file(experiment_toml.hpp.in ${FJTUNE_GENERATED_DIR}/fjtune/experiment_toml.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/experiment.toml)
# Part 6's arm is configs/arm2.toml (docs/model.md section 8), embedded the same way.
file(READ ${PROJECT_SOURCE_DIR}/configs/arm2.toml FJTUNE_ARM_TOML)
configure_file(arm_toml.hpp.in ${FJTUNE_GENERATED_DIR}/fjtune/arm_toml.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/arm2.toml)
