# hairlab_sim: scenes, heads, wig generators, the Kinect v2 sensor models and
# ground truth (docs/simulator.md). Links core and Embree; never linked by recon.
hairlab_add_library(NAME hairlab_sim
  SOURCES
    color_render.cc
    embree_scene.cc
    head.cc
    mesh.cc
    placement.cc
    scene.cc
    simulate.cc
    strand_file_wig.cc
    tof_depth.cc
    truth_render.cc
    wig.cc
    wig_style.cc
    wig_children.cc
  LIBS hairlab_core embree TBB::tbb)

hairlab_add_tests(MODULE sim
  SOURCES
    color_render_test.cc
    embree_scene_test.cc
    head_test.cc
    mesh_test.cc
    placement_test.cc
    scene_test.cc
    simulate_test.cc
    tof_depth_test.cc
    wig_style_test.cc
    wig_test.cc
    wig_children_test.cc
  LIBS hairlab_sim)

# The renders' lane-wise loops (over the 16 sub-rays of a packet) vectorise only
# without errno handling (sqrt) and with selects allowed to evaluate both sides
# (no trapping math: hairlab never enables floating-point exceptions). Neither
# changes a result: no reassociation, no fast-math.
set_source_files_properties(tof_depth.cc color_render.cc embree_scene.cc PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
