# hairlab_sim: scenes, heads, wig generators, the Kinect v2 sensor models and
# ground truth. Links core and Embree; never linked by recon.
set(SIM_SOURCES)
set(SIM_TESTS)
# Each part lists its sources in its own file while the module is being built.
foreach(part wig render)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
    include("${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake")
  endif()
endforeach()
if(SIM_SOURCES)
  hairlab_add_library(NAME hairlab_sim
    SOURCES ${SIM_SOURCES}
    LIBS hairlab_core embree TBB::tbb)
  if(SIM_TESTS)
    hairlab_add_tests(MODULE sim SOURCES ${SIM_TESTS} LIBS hairlab_sim)
  endif()
endif()
