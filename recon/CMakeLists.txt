# hairlab_recon: the paper's pipeline, one file per stage (rig calibration is calib/).
# Links core only (plus OpenCV, Eigen, Ceres, nanoflann): it must run on real
# captures, so it never sees sim/ or eval/ (nor truth/).
hairlab_add_library(NAME hairlab_recon
  SOURCES
    # Section 4: 2D guide strands, then the streamline stage
    head.cc
    hair_mask.cc
    orientation.cc
    orientation_bins.cc
    enhance.cc
    trace.cc
    streamlines.cc
    segments.cc
    grow2d.cc
    pipeline2d.cc
    # Section 5: 3D hair model
    point_cloud.cc
    icp.cc
    lift.cc
    merge_views.cc
    connect3d.cc
    children.cc
    model_figures.cc
    reconstruct.cc
  LIBS hairlab_core opencv_core opencv_imgproc opencv_ximgproc
       Ceres::ceres nanoflann::nanoflann TBB::tbb)

hairlab_add_tests(MODULE recon
  SOURCES
    head_test.cc
    hair_mask_test.cc
    orientation_test.cc
    orientation_bins_test.cc
    enhance_test.cc
    trace_test.cc
    streamlines_test.cc
    segments_test.cc
    grow2d_test.cc
    pipeline2d_test.cc
    point_cloud_test.cc
    icp_test.cc
    lift_test.cc
    connect3d_test.cc
    merge_views_test.cc
    children_test.cc
    reconstruct_test.cc
  LIBS hairlab_recon)
