#include "armeye/drivers/sim_camera.hpp"

namespace armeye {

bool SimCameraOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(fps > 0.0 && fps <= 1000.0)) return fail("simulation.camera.fps must be in (0, 1000]");
  if (threads < 0) return fail("simulation.camera.threads must be >= 0");
  if (!T_base_scene.matrix().allFinite()) return fail("the scene placement is not finite");
  std::string why;
  if (camera && !camera->IsValid(&why)) return fail("camera intrinsics: " + why);
  return true;
}

}  // namespace armeye
