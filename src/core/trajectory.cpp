// Reference trajectories: see include/fjtune/trajectory.hpp and docs/model.md section 2.
#include "fjtune/trajectory.hpp"

namespace fjtune {

double TrajectorySpec::final_angle() const {
  if (type != TrajectoryType::Waypoints) return qf[0];
  return waypoints.empty() ? qi[0] : waypoints.back().q;
}

double TrajectorySpec::motion_end() const {
  if (type != TrajectoryType::Waypoints) return tf;
  double t = 0.0;
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    t += waypoints[i].move;
    if (i + 1 < waypoints.size()) t += waypoints[i].hold;
  }
  return t;
}

Trajectory::Trajectory(const TrajectorySpec& spec) : q_start_(spec.qi[0]), q_end_(spec.final_angle()) {
  switch (spec.type) {
    case TrajectoryType::Cubic:
      segments_.push_back({0.0, spec.tf, spec.qi[0], spec.qf[0] - spec.qi[0], MoveShape::Cubic});
      break;
    case TrajectoryType::Quintic:
      segments_.push_back({0.0, spec.tf, spec.qi[0], spec.qf[0] - spec.qi[0], MoveShape::Quintic});
      break;
    case TrajectoryType::Septic:
      segments_.push_back({0.0, spec.tf, spec.qi[0], spec.qf[0] - spec.qi[0], MoveShape::Septic});
      break;
    case TrajectoryType::Waypoints: {
      double t = 0.0;
      double q = spec.qi[0];
      for (const Waypoint& wp : spec.waypoints) {
        segments_.push_back({t, wp.move, q, wp.q - q, spec.waypoint_shape});
        t += wp.move + wp.hold;
        q = wp.q;
      }
      break;
    }
  }
}

std::string to_string(TrajectoryType type) {
  switch (type) {
    case TrajectoryType::Cubic: return "cubic";
    case TrajectoryType::Quintic: return "quintic";
    case TrajectoryType::Waypoints: return "waypoints";
    case TrajectoryType::Septic: return "septic";
  }
  return "?";
}

std::string to_string(MoveShape shape) {
  switch (shape) {
    case MoveShape::Cubic: return "cubic";
    case MoveShape::Quintic: return "quintic";
    case MoveShape::Septic: return "septic";
  }
  return "?";
}

TrajectorySpec TrajectorySpec::joint(int j) const {
  TrajectorySpec t = *this;
  t.qi[0] = qi[static_cast<std::size_t>(j)];
  t.qf[0] = qf[static_cast<std::size_t>(j)];
  return t;
}

}  // namespace fjtune
