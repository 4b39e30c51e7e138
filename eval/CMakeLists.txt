# hairlab_eval: metrics against ground truth, reports, and the sweep engine.
# Links core and nanoflann only: it drives sim and recon through the hairlab
# subcommands, never by linking them.
set(EVAL_SOURCES)
set(EVAL_TESTS)
foreach(part metrics sweep)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
    include("${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
  endif()
endforeach()
if(EVAL_SOURCES)
  hairlab_add_library(NAME hairlab_eval
    SOURCES ${EVAL_SOURCES}
    LIBS hairlab_core nanoflann::nanoflann TBB::tbb)
  if(EVAL_TESTS)
    hairlab_add_tests(MODULE eval SOURCES ${EVAL_TESTS} LIBS hairlab_eval)
  endif()
endif()
