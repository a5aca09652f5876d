// hybridnn's compiled core: the classes Python binds (bindings.cpp), on Eigen alone.
//
// PlantCore is the built-in plant's step (plant_step.cpp), ControllerCore the hybrid
// controller's evaluation and the loops around it (controller_step.cpp); their Pinocchio
// models live behind a pointer, so that the binding's translation unit needs no Pinocchio.
#pragma once

#include <memory>
#include <string>
#include <tuple>

#include "settings.hpp"

namespace hybridnn {

struct Plant;
struct Controller;

class PlantCore {
 public:
  // The model serialised by pinocchio.Model.saveToString, the tool frame, the contact's settings.
  PlantCore(const std::string& model, int frame, const PlantSettings& settings);
  ~PlantCore();
  PlantCore(const PlantCore&) = delete;
  PlantCore& operator=(const PlantCore&) = delete;

  long nq() const;
  long nv() const;
  const PlantSettings& settings() const;
  // One classical RK4 step of dt under a held tau; offsets: the surface's at t, t + dt/2, t + dt.
  std::tuple<Vec, Vec> step(const Vec& q, const Vec& v, const Vec& tau, double dt,
                            const Eigen::Vector3d& offsets);
  // steps steps of dt from (q, v) in C++ (the surface not displaced): final q, v, each step [us].
  std::tuple<Vec, Vec, Vec> run(const Vec& q, const Vec& v, const Vec& tau, double dt,
                                long steps);
  // The contact at (q, v), the surface displaced by offset.
  Contact contact(const Vec& q, const Vec& v, double offset);
  Vec acceleration(const Vec& q, const Vec& v, const Vec& tau, double offset);
  Plant& impl() { return *plant_; }  // for the controller's loops

 private:
  std::unique_ptr<Plant> plant_;
};

class ControllerCore {
 public:
  // The controller's model (its kinematics), the model whose h it adds (empty: none), the tool
  // frame, the task's rows m and position rows nx, its settings, the touch latch's free gap.
  ControllerCore(const std::string& model, const std::string& dynamics, int frame, int rows,
                 int position_rows, const ControllerSettings& settings, double free_gap);
  ~ControllerCore();
  ControllerCore(const ControllerCore&) = delete;
  ControllerCore& operator=(const ControllerCore&) = delete;

  long nq() const;
  long nv() const;
  long rows() const;
  long position_rows() const;
  long planes() const;
  double free_gap() const;
  // The settings it computes with; configure checks their sizes (std::invalid_argument).
  const ControllerSettings& settings() const;
  void configure(const ControllerSettings& settings);
  // The gains a controller moves from step to step (K, K+, K-, the force directions).
  void move_gains(const Mat& K, const Mat& K_plus, const Mat& K_minus, const Mat& normals);
  // The network: its weights (W (hidden + 1, nv) then V (n_in + 1, hidden), row-major) stay
  // the caller's (read by an evaluation, stepped by the loops); null: none.
  void bind_network(double* theta, long inputs, long hidden, const NetworkSettings& settings);
  const NetworkSettings& network() const;
  long weights() const;

  Evaluation evaluate(const Inputs& in);
  // The last evaluation's time in C++, count times [us]; or its Pinocchio calls' (floor).
  Vec time(long count, bool floor);
  // One continuous-time RK4 step of plant, controller and weights (three reference rows:
  // t, t + h/2, t + h); the first stage's evaluation and (q, v) at the end.
  std::tuple<Evaluation, Vec, Vec> continuous_step(PlantCore& plant, const Vec& q, const Vec& v,
                                                   double h, const References& refs,
                                                   const Eigen::Vector3d& offsets,
                                                   const Vec& armed, const Vec& integral,
                                                   bool measured_wrench);
  // The sampled closed loop, one period per reference row; q, v and state: the end's.
  LoopLog run(PlantCore& plant, Vec& q, Vec& v, long substeps, const References& refs,
              LoopState& state, const LoopLimits& limits);

 private:
  std::unique_ptr<Controller> ctrl_;
};

}  // namespace hybridnn
