# Diagnostics for a person (they read ground truth and print tables; no
# timings): one executable per tools/<name>.cc, built into build/tools/<name>,
# each with --help. Benchmarks are bench/; the experiments' own commands are
# the `hairlab` executable.
file(GLOB HAIRLAB_TOOL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(FILTER HAIRLAB_TOOL_SOURCES EXCLUDE REGEX "_test\\.cc$")
foreach(src ${HAIRLAB_TOOL_SOURCES})
  get_filename_component(tool ${src} NAME_WE)
  add_executable(${tool} ${src})
  hairlab_apply_common(${tool})
  target_link_libraries(${tool} PRIVATE hairlab_core hairlab_sim hairlab_recon hairlab_eval
                                        CLI11::CLI11)
  set_target_properties(${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/tools")
  list(APPEND HAIRLAB_TOOLS ${tool})
endforeach()

hairlab_add_tests(MODULE tools SOURCES tools_test.cc LIBS hairlab_core)
if(HAIRLAB_BUILD_TESTS)
  add_dependencies(tools_tests ${HAIRLAB_TOOLS})
endif()
