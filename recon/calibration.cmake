# Rig calibration from a checkerboard (issue 7): board detection in color and
# IR, per-sensor color_from_depth and depth offset, extrinsics between sensors.
list(APPEND RECON_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/board_detect.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/rig_calibration.cc)
list(APPEND RECON_TESTS
  ${CMAKE_CURRENT_SOURCE_DIR}/board_detect_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/rig_calibration_test.cc)
