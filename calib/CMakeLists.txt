# hairlab_calib: rig calibration from a checkerboard (the paper's Section 3):
# board detection, the joint solve of the sensors' poses, and its synthetic
# test views. Links core only (plus OpenCV, Eigen, Ceres); nothing in the
# strand pipeline depends on it, and it never sees sim/ or eval/.
hairlab_add_library(NAME hairlab_calib
  SOURCES
    board_detect.cc
    board_labeling.cc
    board_plane_depth.cc
    observation.cc
    rig_initialisation.cc
    rig_solver.cc
    calibration_report.cc
    rig_calibration.cc
  LIBS hairlab_core opencv_core opencv_imgproc opencv_calib3d Ceres::ceres)

hairlab_add_tests(MODULE calib
  SOURCES
    board_detect_test.cc
    rig_calibration_test.cc
  LIBS hairlab_calib)
