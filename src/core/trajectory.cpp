// Reference trajectories: see include/fjtune/trajectory.hpp and MODEL.md section 2.
#include "fjtune/trajectory.hpp"

namespace fjtune {

double TrajectorySpec::final_angle() const {
  if (type != TrajectoryType::Waypoints) return qf;
  return waypoints.empty() ? qi : waypoints.back().q;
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

Trajectory::Trajectory(const TrajectorySpec& spec) : q_start_(spec.qi), q_end_(spec.final_angle()) {
  switch (spec.type) {
    case TrajectoryType::Cubic:
      segments_.push_back({0.0, spec.tf, spec.qi, spec.qf - spec.qi, MoveShape::Cubic});
      break;
    case TrajectoryType::Quintic:
      segments_.push_back({0.0, spec.tf, spec.qi, spec.qf - spec.qi, MoveShape::Quintic});
      break;
    case TrajectoryType::Waypoints: {
      double t = 0.0;
      double q = spec.qi;
      for (const Waypoint& wp : spec.waypoints) {
        segments_.push_back({t, wp.move, q, wp.q - q, spec.waypoint_shape});
        t += wp.move + wp.hold;
        q = wp.q;
      }
      break;
    }
  }
}

ReferenceSample Trajectory::at(double t) const {
  double q_rest = q_start_;
  for (const Segment& seg : segments_) {
    if (t < seg.t0) return {q_rest, 0.0, 0.0};
    const double T = seg.duration;
    if (t < seg.t0 + T) {
      const double tau = t - seg.t0;
      const double d = seg.dq;
      if (seg.shape == MoveShape::Cubic) {
        // MODEL.md section 2, written exactly as there.
        return {seg.q0 + 3.0 * d * tau * tau / (T * T) - 2.0 * d * tau * tau * tau / (T * T * T),
                6.0 * d * tau / (T * T) - 6.0 * d * tau * tau / (T * T * T),
                6.0 * d / (T * T) - 12.0 * d * tau / (T * T * T)};
      }
      const double s = tau / T;
      const double s2 = s * s;
      const double s3 = s2 * s;
      return {seg.q0 + d * s3 * (10.0 - 15.0 * s + 6.0 * s2),
              d * 30.0 * s2 * (1.0 - 2.0 * s + s2) / T,
              d * 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (T * T)};
    }
    q_rest = seg.q0 + seg.dq;
  }
  return {q_end_, 0.0, 0.0};
}

std::string to_string(TrajectoryType type) {
  switch (type) {
    case TrajectoryType::Cubic: return "cubic";
    case TrajectoryType::Quintic: return "quintic";
    case TrajectoryType::Waypoints: return "waypoints";
  }
  return "?";
}

std::string to_string(MoveShape shape) { return shape == MoveShape::Cubic ? "cubic" : "quintic"; }

}  // namespace fjtune
