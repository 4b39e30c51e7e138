# Helpers so that adding a source, a test or a benchmark is a one-line change.

# Warnings for project code only (dependencies' headers are SYSTEM includes).
set(HAIRLAB_WARNINGS -Wall -Wextra -Wpedantic -Wno-sign-compare -Wno-missing-field-initializers)

function(hairlab_apply_common target)
  target_compile_options(${target} PRIVATE ${HAIRLAB_WARNINGS})
  target_include_directories(${target} PUBLIC "${PROJECT_SOURCE_DIR}")
  if(HAIRLAB_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(HAIRLAB_FUZZ)
    # Coverage for libFuzzer in every object; only the harnesses link its main.
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                           -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()

# Tests and benchmarks find bundled files (scenes/) and ../shared/data through
# HAIRLAB_SOURCE_DIR. Libraries and the executable never see it: they take
# paths from the command line, and an absolute path in every compile command
# would defeat ccache across clones.
function(hairlab_define_source_dir target)
  target_compile_definitions(${target} PRIVATE HAIRLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

# hairlab_add_library(NAME hairlab_core SOURCES a.cc b.cc LIBS PUBLIC_DEPS...)
function(hairlab_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(${ARG_NAME} STATIC ${ARG_SOURCES})
  hairlab_apply_common(${ARG_NAME})
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
endfunction()

# hairlab_add_tests(MODULE core SOURCES a_test.cc b_test.cc LIBS hairlab_core [LABELS slow])
# One executable per module (one link instead of one per file); every test is
# registered as <module>/<Suite>.<Name>, so `ctest -R core/` runs one module.
function(hairlab_add_tests)
  cmake_parse_arguments(ARG "" "MODULE" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT HAIRLAB_BUILD_TESTS)
    return()
  endif()
  set(exe ${ARG_MODULE}_tests)
  add_executable(${exe} ${ARG_SOURCES})
  hairlab_apply_common(${exe})
  target_link_libraries(${exe} PRIVATE ${ARG_LIBS} hairlab_testing GTest::gtest GTest::gtest_main)
  hairlab_define_source_dir(${exe})
  set(labels ${ARG_MODULE} ${ARG_LABELS})
  gtest_discover_tests(${exe}
    TEST_PREFIX "${ARG_MODULE}/"
    DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY "${PROJECT_BINARY_DIR}"
    PROPERTIES LABELS "${labels}" TIMEOUT 600
               ENVIRONMENT "HAIRLAB_BIN=${PROJECT_BINARY_DIR}/hairlab")
endfunction()

# hairlab_add_bench(NAME bench_core_hair_io SOURCES hair_io_bench.cc LIBS hairlab_core)
function(hairlab_add_bench)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT HAIRLAB_BUILD_BENCH)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  hairlab_apply_common(${ARG_NAME})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark benchmark::benchmark_main)
  hairlab_define_source_dir(${ARG_NAME})
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
endfunction()
