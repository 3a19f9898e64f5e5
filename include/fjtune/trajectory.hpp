#pragma once
// Reference trajectories for the link (docs/model.md section 2, paper eqs. 7-9).
//   cubic:     q = qi + d (3 s² - 2 s³),           s = t/tf, d = qf - qi (zero speed at both ends)
//   quintic:   q = qi + d (10 s³ - 15 s⁴ + 6 s⁵)   (zero speed and acceleration at both ends)
//   septic:    q = qi + d (35 s⁴ - 84 s⁵ + 70 s⁶ - 20 s⁷)   (zero speed, acceleration and jerk at
//              both ends; docs/model.md section 12.1)
//   waypoints: from qi, a move to each waypoint in turn (cubic or quintic, over `move` s),
//              then a hold at it for `hold` s; after the last move the reference stays put.
// Before t = 0 the reference is qi; after the last move it is the final angle with zero rates.
// Every sample carries the derivatives up to the 4th (jerk j, snap s) for the link-side laws
// (docs/model.md section 12.1). The cubic is only C¹: inside a move j = -12 d/tf³ and s = 0, and the
// steps of a at both ends (the Dirac impulses of j there are dropped) are part of the contract.
#include <array>
#include <string>
#include <vector>

namespace fjtune {

enum class TrajectoryType { Cubic, Quintic, Waypoints, Septic };
enum class MoveShape { Cubic, Quintic, Septic };

struct Waypoint {
  double q = 0.0;     // target link angle, rad
  double move = 1.0;  // duration of the move to it, s (> 0)
  double hold = 0.0;  // time held there before the next move, s (>= 0)
};

inline constexpr int kMaxTrajectoryJoints = 6;  // = kMaxJoints (plant.hpp)

struct TrajectorySpec {
  TrajectoryType type = TrajectoryType::Cubic;
  // Per joint, base outwards (an arm: docs/model.md section 8); the single joint uses [0].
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
  double j = 0.0;  // jerk, rad/s³
  double s = 0.0;  // snap, rad/s⁴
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
    if (t < seg.t0) return {q_rest, 0.0, 0.0, 0.0, 0.0};
    const double T = seg.duration;
    if (t < seg.t0 + T) {
      const double tau = t - seg.t0;
      const double d = seg.dq;
      if (seg.shape == MoveShape::Cubic) {
        // docs/model.md section 2, written exactly as there; j and s as section 12.1 says.
        return {seg.q0 + 3.0 * d * tau * tau / (T * T) - 2.0 * d * tau * tau * tau / (T * T * T),
                6.0 * d * tau / (T * T) - 6.0 * d * tau * tau / (T * T * T),
                6.0 * d / (T * T) - 12.0 * d * tau / (T * T * T),
                -12.0 * d / (T * T * T),
                0.0};
      }
      const double s = tau / T;
      const double s2 = s * s;
      const double s3 = s2 * s;
      if (seg.shape == MoveShape::Septic) {
        // docs/model.md section 12.1, written as there.
        const double s4 = s3 * s, s5 = s4 * s, s6 = s5 * s, s7 = s6 * s;
        return {seg.q0 + d * (35.0 * s4 - 84.0 * s5 + 70.0 * s6 - 20.0 * s7),
                d / T * (140.0 * s3 - 420.0 * s4 + 420.0 * s5 - 140.0 * s6),
                d / (T * T) * (420.0 * s2 - 1680.0 * s3 + 2100.0 * s4 - 840.0 * s5),
                d / (T * T * T) * (840.0 * s - 5040.0 * s2 + 8400.0 * s3 - 4200.0 * s4),
                d / (T * T * T * T) * (840.0 - 10080.0 * s + 25200.0 * s2 - 16800.0 * s3)};
      }
      return {seg.q0 + d * s3 * (10.0 - 15.0 * s + 6.0 * s2),
              d * 30.0 * s2 * (1.0 - 2.0 * s + s2) / T,
              d * 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (T * T),
              d * 60.0 * (1.0 - 6.0 * s + 6.0 * s2) / (T * T * T),
              d * 360.0 * (2.0 * s - 1.0) / (T * T * T * T)};
    }
    q_rest = seg.q0 + seg.dq;
  }
  return {q_end_, 0.0, 0.0, 0.0, 0.0};
}

std::string to_string(TrajectoryType type);
std::string to_string(MoveShape shape);

}  // namespace fjtune
