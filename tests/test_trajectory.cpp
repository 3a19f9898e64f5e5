// Reference trajectories (MODEL.md section 2): boundary conditions and derivatives.
#include <gtest/gtest.h>

#include <cmath>

#include "fjtune/trajectory.hpp"

using namespace fjtune;

namespace {

TrajectorySpec spec_of(TrajectoryType type) {
  TrajectorySpec s;
  s.type = type;
  s.qi[0] = 0.3;
  s.qf[0] = -1.2;
  s.tf = 0.8;
  if (type == TrajectoryType::Waypoints) {
    s.waypoints = {{1.0, 0.5, 0.2}, {-0.5, 0.7, 0.3}, {0.25, 0.4, 0.0}};
  }
  return s;
}

// Central differences of q and w against w and a at interior points of every move.
void expect_consistent_derivatives(const Trajectory& tr, double t_end) {
  const double h = 1e-6;
  for (double t = 0.013; t < t_end; t += 0.037) {
    const ReferenceSample m = tr.at(t - h), p = tr.at(t + h), c = tr.at(t);
    EXPECT_NEAR((p.q - m.q) / (2 * h), c.w, 1e-6 * (1 + std::abs(c.w))) << "t = " << t;
    EXPECT_NEAR((p.w - m.w) / (2 * h), c.a, 1e-5 * (1 + std::abs(c.a))) << "t = " << t;
  }
}

}  // namespace

TEST(Trajectory, CubicIsMODELsFormula) {
  const TrajectorySpec s = spec_of(TrajectoryType::Cubic);
  const Trajectory tr(s);
  const double d = s.qf[0] - s.qi[0], t = 0.3;
  EXPECT_DOUBLE_EQ(tr.at(t).q, s.qi[0] + 3 * d * t * t / (s.tf * s.tf) - 2 * d * t * t * t / std::pow(s.tf, 3));
  EXPECT_DOUBLE_EQ(tr.at(t).w, 6 * d * t / (s.tf * s.tf) - 6 * d * t * t / std::pow(s.tf, 3));
  EXPECT_DOUBLE_EQ(tr.at(t).a, 6 * d / (s.tf * s.tf) - 12 * d * t / std::pow(s.tf, 3));
}

TEST(Trajectory, CubicAndQuinticMeetTheirBoundaryConditions) {
  for (TrajectoryType type : {TrajectoryType::Cubic, TrajectoryType::Quintic}) {
    const TrajectorySpec s = spec_of(type);
    const Trajectory tr(s);
    const ReferenceSample start = tr.at(0.0), end = tr.at(s.tf - 1e-12), after = tr.at(s.tf + 0.5);
    EXPECT_DOUBLE_EQ(start.q, s.qi[0]);
    EXPECT_DOUBLE_EQ(start.w, 0.0);
    EXPECT_NEAR(end.q, s.qf[0], 1e-9);
    EXPECT_NEAR(end.w, 0.0, 1e-9);
    EXPECT_EQ(after.q, s.qf[0]);
    EXPECT_EQ(after.w, 0.0);
    EXPECT_EQ(after.a, 0.0);
    if (type == TrajectoryType::Quintic) {
      EXPECT_DOUBLE_EQ(start.a, 0.0);
      EXPECT_NEAR(end.a, 0.0, 1e-9);
    } else {
      EXPECT_NEAR(start.a, 6 * (s.qf[0] - s.qi[0]) / (s.tf * s.tf), 1e-12);  // a cubic starts with a jump
    }
    EXPECT_NEAR(tr.at(0.5 * s.tf).q, 0.5 * (s.qi[0] + s.qf[0]), 1e-12);  // both are symmetric
    expect_consistent_derivatives(tr, s.tf);
  }
}

TEST(Trajectory, WaypointsMoveAndHold) {
  const TrajectorySpec s = spec_of(TrajectoryType::Waypoints);
  const Trajectory tr(s);
  EXPECT_DOUBLE_EQ(s.motion_end(), 0.5 + 0.2 + 0.7 + 0.3 + 0.4);
  EXPECT_DOUBLE_EQ(s.final_angle(), 0.25);
  EXPECT_DOUBLE_EQ(tr.at(0.0).q, s.qi[0]);
  // Holding at each waypoint, with zero rates.
  for (double t : {0.5, 0.6, 0.69999}) {
    EXPECT_NEAR(tr.at(t).q, 1.0, 1e-9);
    EXPECT_NEAR(tr.at(t).w, 0.0, 1e-9);
  }
  for (double t : {1.4, 1.5, 1.69999}) EXPECT_NEAR(tr.at(t).q, -0.5, 1e-9);
  EXPECT_EQ(tr.at(2.1).q, 0.25);
  EXPECT_EQ(tr.at(5.0).q, 0.25);
  // Continuous position and speed across every junction.
  for (double tj : {0.5, 0.7, 1.4, 1.7, 2.1}) {
    EXPECT_NEAR(tr.at(tj - 1e-9).q, tr.at(tj + 1e-9).q, 1e-7);
    EXPECT_NEAR(tr.at(tj - 1e-9).w, tr.at(tj + 1e-9).w, 1e-6);
  }
  expect_consistent_derivatives(tr, s.motion_end());
}
