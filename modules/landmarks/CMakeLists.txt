# modules/landmarks: algorithm core (maploc_landmarks, no LCM), node adapter (maploc_landmarks_node)
# and CLI commands (maploc_landmarks_tools).
maploc_add_library(maploc_landmarks
  SOURCES src/assignment.cpp src/motion.cpp src/tracker.cpp src/odometry_buffer.cpp
  DEPS maploc_common Eigen3::Eigen)

maploc_add_adapter(maploc_landmarks_node node SOURCES landmarks_node.cpp
  DEPS maploc_runtime maploc_landmarks maploc_map maploc_common_node maploc_lcmtypes)
maploc_add_adapter(maploc_landmarks_tools tools SOURCES landmarks_cli.cpp landmarks_bench.cpp landmarks_eval.cpp
  DEPS maploc_runtime maploc_landmarks maploc_landmarks_node maploc_sim maploc_map)

maploc_add_test(landmarks_test
  SOURCES test/assignment_test.cpp test/motion_test.cpp test/tracker_sim_test.cpp test/tracker_test.cpp test/odometry_buffer_test.cpp
  DEPS maploc_landmarks maploc_sim)

maploc_add_test(landmarks_node_test
  SOURCES test/landmarks_node_test.cpp test/landmarks_eval_test.cpp
  DEPS maploc_landmarks_tools maploc_landmarks)
