#pragma once
// The placerec node: CAMERA_PANO (pano_frame_t) -> PLACE_MATCH (place_match_t), paper A §2.1.
namespace maploc::placerec {
/// Registers the module type "placerec" with the runtime (called from RegisterPlacerecCli).
void RegisterPlacerecNode();
}  // namespace maploc::placerec
