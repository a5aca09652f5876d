// hybridnn's compiled core: the loops around the controller and the plant, in C++.
//
// The continuous-time RK4 step of plant, controller and weights together
// (hybridnn.simulation.continuous.rk4_closed_loop) and the sampled closed loop with its
// records and safety limits (hybridnn.simulation.compiled_loop); the plant is the core's
// (plant.hpp).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>

#include "hybrid_controller.hpp"
#include "plant.hpp"

namespace hybridnn {

// One RK4 step of plant, controller and weights together (simulation.continuous.
// rk4_closed_loop): refs, three rows at t, t + h / 2, t + h; offsets, the surface's there;
// state as fill's (no rate limit); out1, the first stage's evaluation. q, v: the step's end.
inline void Controller::continuous(Plant& plant, Vec& q, Vec& v, double h, const References& refs,
                                   const double* offsets, const LoopState& state,
                                   bool measured_wrench, Evaluation& out1) {
  const Eigen::Index nw = weights();
  Inputs in;
  Contact contact;
  Evaluation o2, o3, o4;
  const Vec x0 = theta ? Vec(Eigen::Map<const Vec>(theta, nw)) : Vec();
  const auto stage = [&](const Vec& qs, const Vec& vs, int row, Evaluation& out) {
    plant.contact_record(qs, vs, offsets[row], contact);
    fill(in, qs, vs, contact, refs, row, state, false, measured_wrench);
    evaluate(in, out);
    return plant.stage(qs, vs, out.tau, offsets[row]);
  };
  const auto trial = [&](double step, const Evaluation& out) {
    if (theta) Eigen::Map<Vec>(theta, nw) = x0 + step * out.state_rate;
  };
  const double half = 0.5 * h;
  const Vec a1 = stage(q, v, 0, out1);
  const Vec v2 = v + half * a1;
  trial(half, out1);
  const Vec a2 = stage(q + half * v, v2, 1, o2);
  const Vec v3 = v + half * a2;
  trial(half, o2);
  const Vec a3 = stage(q + half * v2, v3, 1, o3);
  const Vec v4 = v + h * a3;
  trial(h, o3);
  const Vec a4 = stage(q + h * v3, v4, 2, o4);
  if (theta) {
    const Vec increment = 6.0 / 6 * (out1.state_rate + 2 * o2.state_rate + 2 * o3.state_rate +
                                     o4.state_rate);
    Eigen::Map<Vec>(theta, nw) = x0 + h / 6 * increment;
    project();
  }
  q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4);
  v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
}

// Frobenius norm, summed in order (network_kernels.frobenius).
inline double frobenius(const double* x, Eigen::Index size) {
  double total = 0.0;
  for (Eigen::Index i = 0; i < size; ++i) total += x[i] * x[i];
  return std::sqrt(total);
}

// A step the run's safety limits stop (simulation.kernels.breach, the weight norms, the
// contact force bound), checked as the Python loop checks it.
inline bool Controller::breaks(const Vec& q, const Vec& v, const Vec& tau, const double* norms,
                               const Vec& force, const LoopLimits& limits) const {
  double total = 0.0;
  for (Eigen::Index i = 0; i < q.size(); ++i) total += q[i];
  for (Eigen::Index i = 0; i < v.size(); ++i) total += v[i];
  for (Eigen::Index i = 0; i < v.size(); ++i) total += tau[i];
  if (!std::isfinite(total)) return true;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::abs(tau[i]) > limits.max_torque || std::abs(v[i]) > limits.max_velocity) return true;
    if (limits.effort.size() > 0 && std::abs(tau[i]) - limits.effort[i] * (1.0 + 1e-9) > 0.0)
      return true;
  }
  for (int i = 0; theta != nullptr && i < 2; ++i)
    if (!std::isfinite(norms[i]) || norms[i] > limits.max_weight_norm) return true;
  for (Eigen::Index i = 0; i < limits.max_force.size(); ++i)
    if (force[i] > limits.max_force[i]) return true;
  return false;
}

// The closed loop in C++ (hybridnn.simulation.compiled_loop): each period, the plant's
// contact at (q, v), the controller's sampled step (HybridController.step: evaluate with the
// rate limit, then the weights' Euler step and norm bound, the last command, the force
// integral, the touch latch) and the plant's RK4 steps under the held torque; the log's row.
// Returns the periods made: fewer where one broke the safety limits (it is logged), at which
// the loop stops.
inline long Controller::run(Plant& plant, Vec& q, Vec& v, long substeps, const References& refs,
                            LoopState& state, const LoopLimits& limits, LoopLog& log) {
  const Eigen::Index n = model.nv, steps = refs.rows();
  Inputs in;
  Evaluation out;
  Contact contact;
  Vec q_next(model.nq), v_next(n);
  const Eigen::Index nw = weights(), nW = (hidden + 1) * n;
  const double zero_offsets[3] = {0.0, 0.0, 0.0};
  for (Eigen::Index k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    plant.contact_record(q, v, 0.0, contact);
    const auto t1 = std::chrono::steady_clock::now();
    fill(in, q, v, contact, refs, k, state, true, false);
    evaluate(in, out);
    if (theta != nullptr) {  // the weights' Euler step, then the norm bound (Network.advance)
      Eigen::Map<Vec>(theta, nw) += s.period * out.state_rate;
      project();
    }
    const bool cut = out.saturated;
    state.last = out.tau;  // CommandLimits.record
    state.has_last = true;
    if (s.ki > 0.0 && !cut) {  // ForceIntegral.record: I += T (K J r / lambda - k_i I), bounded
      J6.setZero();  // J at the sample, as RobotModel.kinematics gives it
      pinocchio::computeFrameJacobian(model, data, q, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
      const Vec tracking = s.K * (J6.topRows(m) * out.r);  // K J r: the force rate not followed
      for (Eigen::Index i = 0; i < p; ++i) {
        const double rate = tracking[i] / s.lam - s.ki * state.integral[i];
        state.integral[i] =
            std::min(std::max(state.integral[i] + s.period * rate, -s.bound[i]), s.bound[i]);
      }
    }
    for (Eigen::Index i = 0; i < s.offsets.size(); ++i) {  // TouchCap.record (touch_latch)
      if (contact.force[i] > 0.0) {
        if (refs.fd(k, i) - contact.force[i] <= s.release[i]) state.armed[i] = 0.0;
      } else {
        double gap = s.offsets[i];
        for (Eigen::Index j = 0; j < nx; ++j) gap -= s.normals(i, j) * out.x[j];
        if (gap > free_gap) state.armed[i] = 1.0;
      }
    }
    const double norms[2] = {theta ? frobenius(theta, nW) : 0.0,
                             theta ? frobenius(theta + nW, nw - nW) : 0.0};
    const auto t2 = std::chrono::steady_clock::now();
    log.q.row(k) = q.transpose(), log.v.row(k) = v.transpose(), log.x.row(k) = out.x.transpose();
    log.position.row(k) = contact.position.transpose(), log.force.row(k) = contact.force.transpose();
    log.tau.row(k) = out.tau.transpose(), log.r.row(k) = out.r.transpose();
    log.saturated[k] = cut ? 1.0 : 0.0, log.condition[k] = out.condition;
    log.damping[k] = out.damping, log.nullspace_error[k] = out.nullspace_error;
    log.weight_norm_W[k] = norms[0], log.weight_norm_V[k] = norms[1];
    log.step_us[k] = std::chrono::duration<double, std::micro>(t2 - t1).count();
    for (long j = 0; j < substeps; ++j) {
      plant.step(q, v, out.tau, s.period / substeps, zero_offsets, q_next, v_next);
      q.swap(q_next);
      v.swap(v_next);
    }
    log.times[k] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                       .count();
    if (breaks(q, v, out.tau, norms, contact.force, limits)) return k + 1;
  }
  return steps;
}

}  // namespace hybridnn
