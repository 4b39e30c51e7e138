# Scenes, the Embree renderer, the Kinect v2 depth (ToF) and color models, ground
# truth and `simulate` (issue 3). Included by sim/CMakeLists.txt.
list(APPEND SIM_SOURCES
  scene.cc
  embree_scene.cc
  tof_depth.cc
  color_render.cc
  truth_render.cc
  simulate.cc)
list(APPEND SIM_TESTS)
