# Evaluation metrics (issue 4): included by eval/CMakeLists.txt.
list(APPEND EVAL_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/strand_metrics.cc
  ${CMAKE_CURRENT_LIST_DIR}/point_matcher.cc)
list(APPEND EVAL_TESTS
  ${CMAKE_CURRENT_LIST_DIR}/strand_metrics_test.cc)
