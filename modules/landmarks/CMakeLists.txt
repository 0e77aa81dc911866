# modules/landmarks: algorithm core (maploc_landmarks, no LCM), node adapter and CLI commands (maploc_landmarks_cli).
maploc_add_library(maploc_landmarks
  SOURCES src/assignment.cpp src/motion.cpp src/tracker.cpp src/simulator.cpp src/odometry_buffer.cpp
  DEPS maploc_common Eigen3::Eigen)

add_library(maploc_landmarks_cli STATIC src/landmarks_cli.cpp src/landmarks_bench.cpp src/landmarks_node.cpp src/landmarks_eval.cpp)
target_link_libraries(maploc_landmarks_cli PUBLIC maploc_runtime maploc_landmarks)
# LCM's generated decoders store doubles/floats through int64_t*/int32_t* (lcm_coretypes.h,
# __double_decode_array): undefined under strict aliasing. At -O2 GCC then reads a decoded
# local's double fields as their previous value (zeros for `vo_delta_t m{};`). Every target
# that decodes LCM messages needs this flag.
target_compile_options(maploc_landmarks_cli PRIVATE -fno-strict-aliasing)

maploc_add_test(landmarks_test
  SOURCES test/assignment_test.cpp test/motion_test.cpp test/tracker_sim_test.cpp test/tracker_test.cpp test/odometry_buffer_test.cpp
  DEPS maploc_landmarks)

maploc_add_test(landmarks_node_test
  SOURCES test/landmarks_node_test.cpp test/landmarks_eval_test.cpp
  DEPS maploc_landmarks_cli maploc_landmarks)
if(TARGET landmarks_node_test)
  target_compile_options(landmarks_node_test PRIVATE -fno-strict-aliasing)
endif()
