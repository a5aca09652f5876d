// hybridnn's compiled core: the hybrid controller's evaluation (Eq. 2, 24-28, 38) in one call.
//
// The C ABI of the hybrid controller (hybrid_controller.hpp) and of the loops around it
// (closed_loops.hpp), one translation unit: the controller's settings by name, its
// evaluation, its timing, the continuous-time RK4 step and the sampled closed loop.
#include "closed_loops.hpp"

extern "C" {

// The Pinocchio version the core was compiled against (CMakeLists.txt): its ABI.
const char* hybridnn_pinocchio_version() { return HYBRIDNN_PINOCCHIO_VERSION; }

// A controller: its model serialised by pinocchio.Model.saveToString, the tool frame, the
// task's rows m and position rows nx, the number of force directions p; the model whose h it
// adds (null: none). Returns null if a model does not load.
void* hybridnn_controller_new(const char* model, long length, const char* dynamics,
                              long dynamics_length, int frame, int rows, int position_rows,
                              int planes) {
  try {
    auto* ctrl = new Controller(std::string(model, static_cast<size_t>(length)), frame, rows,
                                position_rows, planes);
    if (dynamics != nullptr)
      ctrl->dynamics = std::make_unique<DynamicsModel>(
          std::string(dynamics, static_cast<size_t>(dynamics_length)));
    return ctrl;
  } catch (...) {
    return nullptr;
  }
}

void hybridnn_controller_free(void* ctrl) { delete static_cast<Controller*>(ctrl); }

// One setting by name, row-major (rows, cols); 0 if taken, -1 for an unknown name.
int hybridnn_controller_set(void* ctrl, const char* name, const double* x, long rows, long cols) {
  return static_cast<Controller*>(ctrl)->set(name, x, rows, cols) ? 0 : -1;
}

// The network: its weights (W (hidden + 1, nv) then V (n_in + 1, hidden), row-major) stay the
// caller's, read and never written; null: no network.
void hybridnn_controller_network(void* handle, double* theta, long n_in, long hidden) {
  auto& ctrl = *static_cast<Controller*>(handle);
  ctrl.theta = theta;
  ctrl.n_in = n_in;
  ctrl.hidden = hidden;
}

long hybridnn_controller_input_size(void* ctrl) {
  return static_cast<long>(static_cast<Controller*>(ctrl)->input_size());
}

long hybridnn_loop_log_size(void* ctrl) {
  return static_cast<long>(static_cast<Controller*>(ctrl)->log_size());
}

long hybridnn_controller_output_size(void* ctrl) {
  return static_cast<long>(static_cast<Controller*>(ctrl)->output_size());
}

void hybridnn_controller_evaluate(void* ctrl, const double* in, double* out) {
  static_cast<Controller*>(ctrl)->evaluate(in, out);
}

// One continuous-time RK4 step (Controller::continuous); q, v: the start, then the end.
void hybridnn_continuous_step(void* ctrl, void* plant, double* q, double* v,
                              const double* refs, const double* offsets, const double* state,
                              double* out1, double h) {
  auto& C = *static_cast<Controller*>(ctrl);
  Vec qa = CMap(q, C.model.nq), va = CMap(v, C.model.nv);
  C.continuous(plant, qa, va, h, refs, offsets, state, out1);
  Eigen::Map<Vec>(q, C.model.nq) = qa;
  Eigen::Map<Vec>(v, C.model.nv) = va;
}

// Timing, without Python: the last input evaluated count times (times: each call's [us]), or,
// with floor set, the Pinocchio calls one evaluation makes (the kinematic pass, the frame's
// Jacobian and its rate, two RNEA passes with a model) count times.
void hybridnn_controller_time(void* handle, const double* in, double* out, long count,
                              int floor, double* times) {
  auto& C = *static_cast<Controller*>(handle);
  const Eigen::Index nq = C.model.nq, n = C.model.nv;
  const CMap q(in + 4, nq), v(in + 4 + nq, n);
  for (long k = 0; k < count; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    if (floor == 0) {
      C.evaluate(in, out);
    } else {
      pinocchio::computeJointJacobiansTimeVariation(C.model, C.data, q, v);
      pinocchio::updateFramePlacement(C.model, C.data, C.frame);
      pinocchio::getFrameJacobian(C.model, C.data, C.frame, pinocchio::LOCAL_WORLD_ALIGNED, C.J6);
      pinocchio::getFrameJacobianTimeVariation(C.model, C.data, C.frame,
                                               pinocchio::LOCAL_WORLD_ALIGNED, C.Jdot6);
      if (C.dynamics) C.dynamics->h(q, v, v, v);
    }
    times[k] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                   .count();
  }
}

// The closed loop with a plant of the core (Controller::run); q, v: the start, then the end.
long hybridnn_loop_run(void* ctrl, void* plant, double* q, double* v, long steps, long substeps,
                       const double* refs, double* state, double* log, double* times) {
  auto& C = *static_cast<Controller*>(ctrl);
  Vec qa = CMap(q, C.model.nq), va = CMap(v, C.model.nv);
  const long made = C.run(plant, qa, va, steps, substeps, refs, state, log, times);
  Eigen::Map<Vec>(q, C.model.nq) = qa;
  Eigen::Map<Vec>(v, C.model.nv) = va;
  return made;
}

}  // extern "C"
