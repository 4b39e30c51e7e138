# Section 5 of the paper: point clouds, ICP, lifting, 3D connection, merging
# views, child strands, and the end-to-end reconstruction (issue 6).
list(APPEND RECON_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/point_cloud.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/icp.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lift.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/merge_views.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/connect3d.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/children.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/reconstruct.cc)
list(APPEND RECON_TESTS
  ${CMAKE_CURRENT_SOURCE_DIR}/point_cloud_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/icp_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lift_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/connect3d_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/merge_views_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/children_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/reconstruct_test.cc)
