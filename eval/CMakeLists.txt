# eval/: the evaluator library: trajectories (KITTI/TUM I/O, KITTI segment metric) and plots.
maploc_add_library(maploc_eval
  SOURCES src/trajectory.cpp src/trajectory_plot.cpp
  DEPS maploc_common Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs)
