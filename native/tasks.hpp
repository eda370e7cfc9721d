// The task cost ½ q̈ᵀ H q̈ + gᵀ q̈ of the stack's tasks, from their parameter blocks (see mcret.tasks.base).
#pragma once

#include <vector>

#include "kinematics.hpp"

namespace mcret {

enum TaskKind {
  kPosition = 0,          // frame origin, world
  kRelativePosition = 1,  // frame origin in the axes of a base frame (frame_b)
  kOrientation = 2,       // frame rotation, world
  kNormal = 3,            // surface normal turned onto m (two rows, tangent basis T)
  kDirection = 4,         // unit vector from frame_a to frame_b
  kCoM = 5,               // first `dim` axes of the centre of mass
  kPosture = 6,           // actuated joints
};

// One task: its kind, dimension, frames and the parameter block it shares with Python:
// [weight, max_error, K (dim), D (dim), ω (dim), τ̇_ref (dim), τ̈_ref (dim), target..., extra...].
struct TaskRef {
  int kind;
  int dim;
  int frame_a;
  int frame_b;
  const double* params;
};

// The summed cost of the tasks at the kinematics' current state: H = Σ AᵀA, g = −Σ Aᵀr (H, g overwritten).
class TaskCost {
 public:
  explicit TaskCost(const Kinematics& kin) : kin_(kin) {}
  void set_tasks(std::vector<TaskRef> tasks);
  void compute(const double* q, const double* v, double* H, double* g);
  // The (A, r) rows of one task, as the Python reference computes them (for the tests).
  void rows(const TaskRef& t, const double* q, const double* v, double* A, double* r);

 private:
  // Jacobian J (dim, nv), value error e, velocity, drift of a non-posture task; returns its row count.
  void terms(const TaskRef& t, const double* v, double* J, double* e, double* vel, double* drift);
  const Kinematics& kin_;
  std::vector<TaskRef> tasks_;
  RowMat A_, J6a_, J6b_;
  Vec r_;
};

}  // namespace mcret
