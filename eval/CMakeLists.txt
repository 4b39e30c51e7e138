# hairlab_eval: metrics against ground truth, reports, and the sweep engine.
# Links core, TBB and OpenCV calib3d (the edge-rise statistic finds the board); it drives sim and recon through the hairlab
# subcommands, never by linking them.
hairlab_add_library(NAME hairlab_eval
  SOURCES
    # metrics
    alignment_metrics.cc
    difficulty.cc
    evaluate.cc
    metrics2d.cc
    null_model.cc
    perturb.cc
    point_errors.cc
    point_index.cc
    point_matcher.cc
    sensor_stats.cc
    strand_metrics.cc
    # sweeps, regression baselines, reports
    html.cc
    regress.cc
    report.cc
    report_view3d.cc
    study.cc
    sweep.cc
  LIBS hairlab_core TBB::tbb opencv_calib3d)

hairlab_add_tests(MODULE eval
  SOURCES
    difficulty_test.cc
    evaluate_test.cc
    metrics2d_test.cc
    null_model_test.cc
    perturb_test.cc
    point_errors_test.cc
    point_index_test.cc
    point_matcher_test.cc
    regress_test.cc
    report_test.cc
    sensor_stats_test.cc
    strand_metrics_test.cc
    sweep_test.cc
  LIBS hairlab_eval)
