# Test utilities shared by every module's tests (hairlab_testing), and the
# end-to-end and regression tests of the whole program (tests/*_test.cc,
# registered as tests/<Suite>.<Name>).
add_library(hairlab_testing STATIC testing.cc)
hairlab_apply_common(hairlab_testing)
target_link_libraries(hairlab_testing PUBLIC hairlab_core GTest::gtest)
hairlab_define_source_dir(hairlab_testing)

file(GLOB HAIRLAB_E2E_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
hairlab_add_tests(MODULE tests SOURCES ${HAIRLAB_E2E_TESTS} LIBS hairlab_core hairlab_recon)
# The end-to-end tests run the built executable.
add_dependencies(tests_tests hairlab)
