#pragma once
// Reference trajectories for the link (MODEL.md section 2, paper eqs. 7-9).
//   cubic:     q = qi + d (3 s² - 2 s³),           s = t/tf, d = qf - qi (zero speed at both ends)
//   quintic:   q = qi + d (10 s³ - 15 s⁴ + 6 s⁵)   (zero speed and acceleration at both ends)
//   waypoints: from qi, a move to each waypoint in turn (cubic or quintic, over `move` s),
//              then a hold at it for `hold` s; after the last move the reference stays put.
// Before t = 0 the reference is qi; after the last move it is the final angle with zero rates.
#include <array>
#include <string>
#include <vector>

namespace fjtune {

enum class TrajectoryType { Cubic, Quintic, Waypoints };
enum class MoveShape { Cubic, Quintic };

struct Waypoint {
  double q = 0.0;     // target link angle, rad
  double move = 1.0;  // duration of the move to it, s (> 0)
  double hold = 0.0;  // time held there before the next move, s (>= 0)
};

inline constexpr int kMaxTrajectoryJoints = 6;  // = kMaxJoints (plant.hpp)

struct TrajectorySpec {
  TrajectoryType type = TrajectoryType::Cubic;
  // Per joint, base outwards (an arm: MODEL.md section 8); the single joint uses [0].
  std::array<double, kMaxTrajectoryJoints> qi = filled(0.0);                 // initial link angle, rad
  std::array<double, kMaxTrajectoryJoints> qf = filled(1.5707963267948966);  // final link angle, rad (cubic, quintic)
  double tf = 1.0;                       // duration of the move, s (cubic, quintic)
  MoveShape waypoint_shape = MoveShape::Quintic;  // shape of each waypoint move
  std::vector<Waypoint> waypoints;       // the moves (waypoints only)

  double final_angle() const;    // where joint 0's reference ends, rad
  double motion_end() const;     // time the last move ends, s
  // Joint j's trajectory as a single joint's (qi[0] = qi[j], qf[0] = qf[j]).
  TrajectorySpec joint(int j) const;

  static std::array<double, kMaxTrajectoryJoints> filled(double v) {
    std::array<double, kMaxTrajectoryJoints> a;
    a.fill(v);
    return a;
  }
};

struct ReferenceSample {
  double q = 0.0;  // rad
  double w = 0.0;  // rad/s
  double a = 0.0;  // rad/s²
};

// A trajectory evaluated by time; built once, then evaluated without allocating.
class Trajectory {
 public:
  explicit Trajectory(const TrajectorySpec& spec);
  ReferenceSample at(double t) const;

 private:
  struct Segment {
    double t0, duration, q0, dq;
    MoveShape shape;
  };
  std::vector<Segment> segments_;
  double q_start_ = 0.0;
  double q_end_ = 0.0;
};

// Inline: evaluated once per sample in the simulation loop.
inline ReferenceSample Trajectory::at(double t) const {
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

std::string to_string(TrajectoryType type);
std::string to_string(MoveShape shape);

}  // namespace fjtune
