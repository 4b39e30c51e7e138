# hairlab_recon: the paper's pipeline, one file per stage, and rig calibration.
# Links core only (plus OpenCV, Eigen, Ceres, nanoflann): it must run on real
# captures, so it never sees sim/ or eval/ (nor truth/).
set(RECON_SOURCES)
set(RECON_TESTS)
foreach(part stages2d stages3d calibration)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
    include("${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
  endif()
endforeach()
if(RECON_SOURCES)
  hairlab_add_library(NAME hairlab_recon
    SOURCES ${RECON_SOURCES}
    LIBS hairlab_core opencv_core opencv_imgproc opencv_ximgproc opencv_calib3d
         Ceres::ceres nanoflann::nanoflann TBB::tbb)
  if(RECON_TESTS)
    hairlab_add_tests(MODULE recon SOURCES ${RECON_TESTS} LIBS hairlab_recon)
  endif()
endif()
