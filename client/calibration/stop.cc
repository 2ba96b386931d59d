#include "client/calibration/stop.h"

namespace perch::calibration {

std::atomic<bool>& StopRequest() {
  static std::atomic<bool> request{false};
  return request;
}

Status StopStatus() { return Status::Unavailable("stopped (interrupted)"); }

}  // namespace perch::calibration
