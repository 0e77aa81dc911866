# modules/landmarks: algorithm core (maploc_landmarks, no LCM), node adapter and CLI commands (maploc_landmarks_cli).
add_library(maploc_landmarks_cli STATIC src/landmarks_cli.cpp)
target_link_libraries(maploc_landmarks_cli PUBLIC maploc_runtime)
