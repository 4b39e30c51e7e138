# Test utilities shared by every module's tests (hairlab_testing), and the
# end-to-end and regression tests of the whole program (tests/*_test.cc,
# registered as tests/<Suite>.<Name>).
add_library(hairlab_testing STATIC testing.cc)
hairlab_apply_common(hairlab_testing)
target_link_libraries(hairlab_testing PUBLIC hairlab_core GTest::gtest)
hairlab_define_source_dir(hairlab_testing)

file(GLOB HAIRLAB_E2E_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
if(HAIRLAB_E2E_TESTS)
  set(e2e_libs hairlab_core)
  foreach(lib hairlab_sim hairlab_recon hairlab_eval)
    if(TARGET ${lib})
      list(APPEND e2e_libs ${lib})
    endif()
  endforeach()
  hairlab_add_tests(MODULE tests SOURCES ${HAIRLAB_E2E_TESTS} LIBS ${e2e_libs})
  add_dependencies(tests_tests hairlab)
endif()
