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
# report's 3D view in a browser), on a tiny reconstruction the fixture makes
# with the real executable. Each test exits 77 (skipped, with a message) when
# its program (blender, chromium) is not installed; CI installs both
# (HAIRLAB_SETUP_EXTRAS=1).
# Debian's python3 first (python3-numpy is installed for it), not a python3
# that a version manager put earlier on PATH.
find_program(HAIRLAB_TOOLS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(HAIRLAB_TOOLS_PYTHON NAMES python3)
if(HAIRLAB_BUILD_TESTS AND HAIRLAB_TOOLS_PYTHON)
  set(tools_fixture "${PROJECT_BINARY_DIR}/tools_fixture")
  add_test(NAME tools/Fixture.TinyReconstructionWithErrorsAndReport
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tools/make_small_reconstruction.sh"
                   "$<TARGET_FILE:hairlab>" "${tools_fixture}")
  set_tests_properties(tools/Fixture.TinyReconstructionWithErrorsAndReport PROPERTIES
                       FIXTURES_SETUP tools_recon LABELS tools TIMEOUT 900)
  add_test(NAME tools/BlenderImport.CountsBoundsAndErrorsMatchTheFiles
           COMMAND ${HAIRLAB_TOOLS_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/tools/blender_import_test.py"
                   "$<TARGET_FILE:hairlab>" "${tools_fixture}" "${tools_fixture}/blender")
  add_test(NAME tools/ReportInChromium.DrawsTheViewWithoutJavaScriptErrors
           COMMAND ${HAIRLAB_TOOLS_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/tools/report_browser_test.py"
                   "${tools_fixture}/report.html" "${tools_fixture}/errors.ply"
                   "${tools_fixture}/capture/truth/head.obj" "${tools_fixture}/chromium"
                   "$<TARGET_FILE:hairlab>")
  set_tests_properties(tools/BlenderImport.CountsBoundsAndErrorsMatchTheFiles
                       tools/ReportInChromium.DrawsTheViewWithoutJavaScriptErrors PROPERTIES
                       FIXTURES_REQUIRED tools_recon SKIP_RETURN_CODE 77 LABELS tools
                       TIMEOUT 900)
endif()
