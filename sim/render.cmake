# Scenes, the Embree renderer, the Kinect v2 depth (ToF) and color models, ground
# truth and `simulate` (issue 3). Included by sim/CMakeLists.txt.
list(APPEND SIM_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/scene.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/embree_scene.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tof_depth.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/color_render.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/truth_render.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/simulate.cc)
# The tests link scene.cc, which needs the wig generator's sources (wig.cmake).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/wig.cc")
  list(APPEND SIM_TESTS
    ${CMAKE_CURRENT_SOURCE_DIR}/tof_depth_test.cc
    ${CMAKE_CURRENT_SOURCE_DIR}/color_render_test.cc
    ${CMAKE_CURRENT_SOURCE_DIR}/scene_test.cc
    ${CMAKE_CURRENT_SOURCE_DIR}/simulate_test.cc)
endif()
