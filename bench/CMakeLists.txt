# Google Benchmark executables, one per hot stage. A file bench/<module>_<what>.cc
# builds the executable bench_<module>_<what> (e.g. eval_metrics.cc ->
# bench_eval_metrics), linked with every hairlab library: adding a benchmark is
# adding its file. `make bench` runs every one of them.
file(GLOB HAIRLAB_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(FILTER HAIRLAB_BENCH_SOURCES INCLUDE REGEX "/(core|sim|recon|calib|eval)_[^/]*\\.cc$")
list(FILTER HAIRLAB_BENCH_SOURCES EXCLUDE REGEX "_test\\.cc$")

# The Embree call instrumentation (embree_calls.h): an executable linking it is
# linked with --wrap for the four Embree query functions. Only the benchmarks
# that measure traversal link it.
add_library(hairlab_bench_embree_calls STATIC embree_calls.cc)
hairlab_apply_common(hairlab_bench_embree_calls)
target_link_libraries(hairlab_bench_embree_calls PUBLIC embree Eigen3::Eigen)
target_link_options(hairlab_bench_embree_calls INTERFACE
  "LINKER:--wrap=rtcIntersect1,--wrap=rtcIntersect16,--wrap=rtcOccluded1,--wrap=rtcOccluded16")

foreach(src ${HAIRLAB_BENCH_SOURCES})
  get_filename_component(stem ${src} NAME_WE)
  hairlab_add_bench(NAME bench_${stem} SOURCES ${src}
    LIBS hairlab_core hairlab_sim hairlab_recon hairlab_calib hairlab_eval)
endforeach()
target_link_libraries(bench_sim_render PRIVATE hairlab_bench_embree_calls)

hairlab_add_tests(MODULE bench SOURCES embree_calls_test.cc
  LIBS hairlab_bench_embree_calls hairlab_sim)
