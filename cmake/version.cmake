# Writes the version header at build time (run by the fjtune_version target on every build):
#   cmake -DSOURCE_DIR=... -DINPUT=version.hpp.in -DOUTPUT=.../version.hpp -DPROJECT_VERSION=x.y.z -P version.cmake
# configure_file leaves OUTPUT untouched when its text is unchanged, so nothing recompiles
# unless `git describe` changed (a commit, a tag, a dirty tree).
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE FJTUNE_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE git_result)
if(NOT git_result EQUAL 0 OR NOT FJTUNE_GIT_DESCRIBE)
  set(FJTUNE_GIT_DESCRIBE "unknown")
endif()
configure_file(${INPUT} ${OUTPUT} @ONLY)
