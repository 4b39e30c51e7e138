# Evaluation metrics (issue 4): included by eval/CMakeLists.txt.
list(APPEND EVAL_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/strand_metrics.cc
  ${CMAKE_CURRENT_LIST_DIR}/point_matcher.cc
  ${CMAKE_CURRENT_LIST_DIR}/perturb.cc
  ${CMAKE_CURRENT_LIST_DIR}/null_model.cc
  ${CMAKE_CURRENT_LIST_DIR}/metrics2d.cc
  ${CMAKE_CURRENT_LIST_DIR}/alignment_metrics.cc
  ${CMAKE_CURRENT_LIST_DIR}/evaluate.cc)
list(APPEND EVAL_TESTS
  ${CMAKE_CURRENT_LIST_DIR}/strand_metrics_test.cc
  ${CMAKE_CURRENT_LIST_DIR}/metrics2d_test.cc
  ${CMAKE_CURRENT_LIST_DIR}/null_model_test.cc
  ${CMAKE_CURRENT_LIST_DIR}/evaluate_test.cc)
