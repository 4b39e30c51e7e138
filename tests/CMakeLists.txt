# Test utilities shared by every module's tests (hairlab_testing), and the
# end-to-end and regression tests of the whole program (tests/*_test.cc,
# registered as tests/<Suite>.<Name>).
add_library(hairlab_testing STATIC testing.cc)
hairlab_apply_common(hairlab_testing)
target_link_libraries(hairlab_testing PUBLIC hairlab_core GTest::gtest)
hairlab_define_source_dir(hairlab_testing)

file(GLOB HAIRLAB_E2E_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
hairlab_add_tests(MODULE tests SOURCES ${HAIRLAB_E2E_TESTS} LIBS hairlab_core hairlab_recon hairlab_sim
                  hairlab_eval)
# The end-to-end tests run the built executable.
add_dependencies(tests_tests hairlab)

# The tools users open results with (scripts/blender/import_hairlab.py and the
# report's 3D view in a browser), on the demo's outputs: the fixture runs
# scripts/demo.sh (the bundled default scene simulated, reconstructed,
# evaluated with --errors, reported) once for both tests. Each test exits 77
# (skipped, with a message) when its program (blender, chromium) is not
# installed; CI installs both (HAIRLAB_SETUP_EXTRAS=1).
# Debian's python3 first (python3-numpy is installed for it), not a python3
# that a version manager put earlier on PATH.
find_program(HAIRLAB_TOOLS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(HAIRLAB_TOOLS_PYTHON NAMES python3)
if(HAIRLAB_BUILD_TESTS AND HAIRLAB_TOOLS_PYTHON)
  set(tools_demo "${PROJECT_BINARY_DIR}/tools_demo")
  add_test(NAME tools/Fixture.TheDemosOutputs
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tools/make_demo_outputs.sh"
                   "$<TARGET_FILE_DIR:hairlab>" "${tools_demo}")
  # COST: the longest test of the suite, started first so that the others
  # run beside it.
  set_tests_properties(tools/Fixture.TheDemosOutputs PROPERTIES
                       FIXTURES_SETUP tools_demo LABELS tools TIMEOUT 900 COST 1000)
  add_test(NAME tools/BlenderImport.CountsBoundsAndErrorsMatchTheFiles
           COMMAND ${HAIRLAB_TOOLS_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/tools/blender_import_test.py"
                   "$<TARGET_FILE:hairlab>" "${tools_demo}" "${tools_demo}/blender")
  add_test(NAME tools/ReportInChromium.DrawsTheViewWithoutJavaScriptErrors
           COMMAND ${HAIRLAB_TOOLS_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/tools/report_browser_test.py"
                   "${tools_demo}" "${tools_demo}/chromium" "$<TARGET_FILE:hairlab>")
  set_tests_properties(tools/BlenderImport.CountsBoundsAndErrorsMatchTheFiles
                       tools/ReportInChromium.DrawsTheViewWithoutJavaScriptErrors PROPERTIES
                       FIXTURES_REQUIRED tools_demo SKIP_RETURN_CODE 77 LABELS tools
                       TIMEOUT 900)
endif()
