# Google Benchmark executables, one per hot stage. A file bench/<module>_<what>.cc
# builds the executable bench_<module>_<what> (e.g. eval_metrics.cc ->
# bench_eval_metrics), linked with every hairlab library: adding a benchmark is
# adding its file.
file(GLOB HAIRLAB_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
foreach(src ${HAIRLAB_BENCH_SOURCES})
  get_filename_component(stem ${src} NAME_WE)
  hairlab_add_bench(NAME bench_${stem} SOURCES ${src}
    LIBS hairlab_core hairlab_sim hairlab_recon hairlab_calib hairlab_eval)
endforeach()
