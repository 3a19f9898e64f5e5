// Reference trajectories (docs/model.md section 2): boundary conditions and derivatives.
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

// docs/model.md section 12.1: the jerk and snap of every shape, and the septic's boundary conditions.
namespace {

// Central differences of a and j against j and s inside the moves (away from the cubic's steps).
void expect_consistent_higher_derivatives(const Trajectory& tr, double t_end) {
  const double h = 1e-6;
  for (double t = 0.013; t < t_end; t += 0.037) {
    const ReferenceSample m = tr.at(t - h), p = tr.at(t + h), c = tr.at(t);
    EXPECT_NEAR((p.a - m.a) / (2 * h), c.j, 1e-5 * (1 + std::abs(c.j))) << "t = " << t;
    EXPECT_NEAR((p.j - m.j) / (2 * h), c.s, 1e-4 * (1 + std::abs(c.s))) << "t = " << t;
  }
}

}  // namespace

TEST(Trajectory, CubicJerkAndSnapAreMODELsAndZeroAfterTheMove) {
  const TrajectorySpec s = spec_of(TrajectoryType::Cubic);
  const Trajectory tr(s);
  const double d = s.qf[0] - s.qi[0];
  for (double t : {0.0, 0.2, 0.5, 0.79}) {
    EXPECT_DOUBLE_EQ(tr.at(t).j, -12.0 * d / std::pow(s.tf, 3)) << t;
    EXPECT_EQ(tr.at(t).s, 0.0) << t;
  }
  for (double t : {s.tf, 1.0, 3.0}) {
    const ReferenceSample r = tr.at(t);
    EXPECT_EQ(r.q, s.qf[0]);
    EXPECT_EQ(r.w, 0.0);
    EXPECT_EQ(r.a, 0.0);
    EXPECT_EQ(r.j, 0.0);
    EXPECT_EQ(r.s, 0.0);
  }
  // The acceleration steps by 6 d/tf² at both ends (part of the contract, not smoothed).
  EXPECT_DOUBLE_EQ(tr.at(0.0).a, 6.0 * d / (s.tf * s.tf));
  EXPECT_NEAR(tr.at(s.tf - 1e-12).a, -6.0 * d / (s.tf * s.tf), 1e-9);
  expect_consistent_higher_derivatives(tr, s.tf);
}

TEST(Trajectory, SepticMeetsItsBoundaryConditionsAndMatchesItsPolynomial) {
  const TrajectorySpec s = spec_of(TrajectoryType::Septic);
  const Trajectory tr(s);
  const double d = s.qf[0] - s.qi[0];
  const ReferenceSample r0 = tr.at(0.0);
  EXPECT_EQ(r0.q, s.qi[0]);
  EXPECT_EQ(r0.w, 0.0);
  EXPECT_EQ(r0.a, 0.0);
  EXPECT_EQ(r0.j, 0.0);
  EXPECT_DOUBLE_EQ(r0.s, 840.0 * d / std::pow(s.tf, 4));
  const ReferenceSample r1 = tr.at(s.tf * (1.0 - 1e-12));
  EXPECT_NEAR(r1.q, s.qf[0], 1e-12);
  EXPECT_NEAR(r1.w, 0.0, 1e-9);
  EXPECT_NEAR(r1.a, 0.0, 1e-8);
  EXPECT_NEAR(r1.j, 0.0, 1e-6);
  const ReferenceSample after = tr.at(s.tf);
  EXPECT_EQ(after.q, s.qf[0]);
  EXPECT_EQ(after.w, 0.0);
  EXPECT_EQ(after.a, 0.0);
  EXPECT_EQ(after.j, 0.0);
  EXPECT_EQ(after.s, 0.0);
  // q against docs/model.md's polynomial, and its derivatives against finite differences.
  const double u = 0.3 / s.tf;
  EXPECT_NEAR(tr.at(0.3).q, s.qi[0] + d * (35 * std::pow(u, 4) - 84 * std::pow(u, 5) + 70 * std::pow(u, 6) - 20 * std::pow(u, 7)), 1e-14);
  expect_consistent_derivatives(tr, s.tf);
  expect_consistent_higher_derivatives(tr, s.tf);
}

TEST(Trajectory, SepticPeakSpeedAndAccelerationAreMODELs) {
  TrajectorySpec s;
  s.type = TrajectoryType::Septic;
  const Trajectory tr(s);
  const double d = s.qf[0] - s.qi[0];
  EXPECT_NEAR(tr.at(0.5 * s.tf).w, 35.0 / 16.0 * d / s.tf, 1e-12);  // the peak, at mid-move
  double w_max = 0.0, a_max = 0.0;
  for (int k = 0; k <= 100000; ++k) {
    const ReferenceSample r = tr.at(k * 1e-5 * s.tf);
    w_max = std::max(w_max, r.w);
    a_max = std::max(a_max, std::abs(r.a));
  }
  EXPECT_NEAR(w_max, 35.0 / 16.0 * d / s.tf, 1e-12);
  EXPECT_NEAR(a_max / (d / (s.tf * s.tf)), 7.513, 5e-4);
  // The cubic's, for comparison: 3/2 d/tf and 6 d/tf².
  s.type = TrajectoryType::Cubic;
  EXPECT_NEAR(Trajectory(s).at(0.5 * s.tf).w, 1.5 * d / s.tf, 1e-12);
}

TEST(Trajectory, QuinticJerkAndSnapMatchFiniteDifferences) {
  const Trajectory tr(spec_of(TrajectoryType::Quintic));
  expect_consistent_higher_derivatives(tr, 0.8);
}
