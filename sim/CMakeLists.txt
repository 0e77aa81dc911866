# sim/: simulated inputs built on real drives (flagged simulated in every log): the scenario
# generator (VO, place matches, landmark observations from KITTI ground truth on the OSM map),
# simulated roadside features, and the landmark scan simulator.
maploc_add_library(maploc_sim
  SOURCES src/scenario.cpp src/sim_features.cpp src/landmark_simulator.cpp
  DEPS maploc_common maploc_eval maploc_map maploc_landmarks maploc_runtime maploc_lcmtypes Eigen3::Eigen)

maploc_add_test(sim_test SOURCES test/sim_features_test.cpp DEPS maploc_sim)
