# modules/landmarks: algorithm core (maploc_landmarks, no LCM), node adapter and CLI commands (maploc_landmarks_cli).
maploc_add_library(maploc_landmarks
  SOURCES src/assignment.cpp src/motion.cpp src/tracker.cpp src/simulator.cpp src/odometry_buffer.cpp
  DEPS maploc_common Eigen3::Eigen)

add_library(maploc_landmarks_cli STATIC src/landmarks_cli.cpp src/landmarks_bench.cpp src/landmarks_node.cpp src/landmarks_eval.cpp)
target_link_libraries(maploc_landmarks_cli PUBLIC maploc_runtime maploc_landmarks maploc_map)

maploc_add_test(landmarks_test
  SOURCES test/assignment_test.cpp test/motion_test.cpp test/tracker_sim_test.cpp test/tracker_test.cpp test/odometry_buffer_test.cpp
  DEPS maploc_landmarks)

maploc_add_test(landmarks_node_test
  SOURCES test/landmarks_node_test.cpp test/landmarks_eval_test.cpp
  DEPS maploc_landmarks_cli maploc_landmarks)

