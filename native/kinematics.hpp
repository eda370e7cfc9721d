// Forward kinematics of a free-floating tree of revolute joints: joint and frame placements, world-aligned
// velocities, accelerations at zero joint acceleration (drifts), point Jacobians and the centre of mass.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace mcret {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec = Eigen::VectorXd;

enum JointKind { kFreeFlyer = 0, kRevolute = 1 };

// The model's tree, as Pinocchio numbers it (joint 0 is the fixed world, parents come before children).
struct Tree {
  int nq = 0;
  int nv = 0;
  std::vector<int> parent, kind, iq, iv;
  std::vector<Mat3> place_R;    // joint placement in the parent joint's frame
  std::vector<Vec3> place_p;
  std::vector<Vec3> axis;       // revolute axis in the joint frame (unit)
  std::vector<double> mass;     // body inertia carried by each joint
  std::vector<Vec3> lever;      // its centre of mass in the joint frame
  std::vector<Mat3> inertia;    // its rotational inertia about the centre of mass, joint axes
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);
  std::vector<int> frame_joint; // each frame's parent joint and placement in it
  std::vector<Mat3> frame_R;
  std::vector<Vec3> frame_p;
};

// Kinematic quantities at (q, v): everything world-aligned, velocities and drifts of joint-frame origins.
class Kinematics {
 public:
  explicit Kinematics(Tree tree);

  void update(const double* q, const double* v);

  const Tree& tree() const { return tree_; }
  int njoints() const { return static_cast<int>(tree_.parent.size()); }
  int nframes() const { return static_cast<int>(tree_.frame_joint.size()); }

  // Joint j: rotation, origin, angular velocity, origin velocity, angular drift, origin drift.
  std::vector<Mat3> R;
  std::vector<Vec3> o, w, vo, alpha, ao;
  // Frame f: rotation and origin; frame_motion(f) is (v, ω, a, α) of its origin (rows of 12).
  RowMat frame_rot;  // (nframes, 9)
  RowMat frame_pos;  // (nframes, 3)
  RowMat frame_motion;  // (nframes, 12): v, ω, classical a, α

  // (6, nv) Jacobian of a world point p moving with joint j (linear rows first), written into J.
  void point_jacobian(int joint, const Vec3& p, double* J) const;
  // Linear rows only, (3, nv), added into J with a factor.
  void add_point_jacobian_linear(int joint, const Vec3& p, double factor, double* J) const;
  // Velocity (linear, angular) and drift (linear, angular) of a world point p moving with joint j.
  void point_motion(int joint, const Vec3& p, Vec3& lin_v, Vec3& ang_v, Vec3& lin_a, Vec3& ang_a) const;

  // Joint-space inertia M(q) (nv, nv, both triangles) and nonlinear effects N(q, v) (Coriolis, centrifugal,
  // gravity) at the last update, by the composite-rigid-body and Newton-Euler recursions in world axes.
  void dynamics(double* M, double* N) const;

  // Centre of mass, its velocity and drift, and its (3, nv) Jacobian (computed at update).
  Vec3 com, com_vel, com_drift;
  RowMat com_jacobian;
  double total_mass = 0.0;

 private:
  Tree tree_;
  std::vector<Vec3> z_;      // world axis of each revolute joint
  std::vector<double> sub_mass_;
  std::vector<Vec3> sub_moment_;  // Σ m c over the subtree
};

// Rotation vector of a rotation matrix (the inverse of Rodrigues' formula), robust near 0 and π.
Vec3 log3(const Mat3& R);

}  // namespace mcret
