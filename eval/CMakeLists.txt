# eval/: the evaluator library: trajectory metrics (drift, KITTI segments), error statistics and
# time to localize, KITTI/TUM trajectory files, and the plotter.
maploc_add_library(maploc_eval
  SOURCES src/trajectory.cpp src/trajectory_io.cpp src/error_stats.cpp src/plot.cpp src/trajectory_plot.cpp
  DEPS maploc_common Eigen3::Eigen fmt::fmt opencv_core opencv_imgproc opencv_imgcodecs)
maploc_add_test(eval_test SOURCES test/eval_test.cpp DEPS maploc_eval)
