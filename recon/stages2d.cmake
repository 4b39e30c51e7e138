# Section 4 of the paper: hair mask, Gabor orientation field, Hong et al.
# enhancement, thinning and tracing, segments, grow-and-connect, and the
# per-sensor 2D pipeline (issue 5).
list(APPEND RECON_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/orientation.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/enhance.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/trace.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/segments.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/grow2d.cc)
list(APPEND RECON_TESTS
  ${CMAKE_CURRENT_SOURCE_DIR}/orientation_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/enhance_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/trace_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/segments_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/grow2d_test.cc)
list(APPEND RECON_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/hair_mask.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline2d.cc)
list(APPEND RECON_TESTS
  ${CMAKE_CURRENT_SOURCE_DIR}/hair_mask_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline2d_test.cc)
