# The sweep engine (issue 8): included by eval/CMakeLists.txt.
list(APPEND EVAL_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/study.cc
  ${CMAKE_CURRENT_LIST_DIR}/sweep.cc
  ${CMAKE_CURRENT_LIST_DIR}/regress.cc
  ${CMAKE_CURRENT_LIST_DIR}/report.cc)
list(APPEND EVAL_TESTS
  ${CMAKE_CURRENT_LIST_DIR}/sweep_test.cc
  ${CMAKE_CURRENT_LIST_DIR}/regress_test.cc)
