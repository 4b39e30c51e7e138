# Heads and the wig generator (issue 3): appended to the sim module's lists.
list(APPEND SIM_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/head.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/wig.cc)
list(APPEND SIM_TESTS
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/head_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/wig_test.cc)
