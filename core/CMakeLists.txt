hairlab_add_library(NAME hairlab_core
  SOURCES
    camera.cc
    capture.cc
    error.cc
    fs.cc
    hair.cc
    hair_io.cc
    iai_import.cc
    image_io.cc
    json_io.cc
    kd_tree.cc
    log.cc
    options.cc
    parallel.cc
    ply.cc
    progress.cc
    rng.cc
    sensor.cc
    stage.cc
    strands2d.cc
    transform.cc
    truth.cc
    units.cc
  LIBS
    Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs
    nlohmann_json::nlohmann_json TBB::tbb Threads::Threads
  PRIVATE_LIBS
    OpenEXR::OpenEXR nanoflann::nanoflann)

hairlab_add_tests(MODULE core
  SOURCES
    camera_test.cc
    capture_test.cc
    hair_io_test.cc
    hair_test.cc
    iai_import_test.cc
    kd_tree_test.cc
    image_io_test.cc
    options_test.cc
    ply_test.cc
    rng_test.cc
    stage_test.cc
    transform_test.cc
    util_test.cc
  LIBS hairlab_core opencv_calib3d)
