// hybridnn's compiled core: the loops around the controller and the plant, in C++.
//
// The continuous-time RK4 step of plant, controller and weights together
// (hybridnn.simulation.continuous.rk4_closed_loop) and the sampled closed loop with its
// records and safety limits (hybridnn.simulation.compiled_loop); the plant is the core's
// (plant_step.cpp), called through its C ABI.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>

#include "hybrid_controller.hpp"

extern "C" {
void hybridnn_plant_contact(void* plant, const double* q, const double* v, double offset,
                            double* out);
void hybridnn_plant_step(void* plant, const double* q, const double* v, const double* tau,
                         double dt, const double* offsets, double* q_out, double* v_out);
void hybridnn_plant_acceleration(void* plant, const double* q, const double* v,
                                 const double* tau, double offset, double* a_out);
}

namespace {

// One RK4 step of plant, controller and weights together (simulation.continuous.
// rk4_closed_loop): refs, three rows at t, t + h / 2, t + h; offsets, the surface's there;
// state as fill's (no rate limit); out1, the first stage's output. q, v: the step's end.
void Controller::continuous(void* plant, Vec& q, Vec& v, double h, const double* refs,
                            const double* offsets, const double* state, double* out1) {
  const Eigen::Index n = model.nv, nw = weights(), ref_size = 3 + 3 * p + 3 * nx;
  Vec in(input_size()), contact(p + 9), o2(output_size()), o3(output_size()), o4(output_size());
  const Vec x0 = theta ? Vec(Eigen::Map<const Vec>(theta, nw)) : Vec();
  const auto stage = [&](const Vec& qs, const Vec& vs, int row, double* out) {
    hybridnn_plant_contact(plant, qs.data(), vs.data(), offsets[row], contact.data());
    fill(in.data(), qs, vs, contact.data(), refs + row * ref_size, state, false);
    evaluate(in.data(), out);
    Vec a(n);
    hybridnn_plant_acceleration(plant, qs.data(), vs.data(), out + 3 * n, offsets[row], a.data());
    return a;
  };
  const auto trial = [&](double step, const double* out) {
    if (theta) Eigen::Map<Vec>(theta, nw) = x0 + step * Eigen::Map<const Vec>(out + 5 * n, nw);
  };
  const double half = 0.5 * h;
  const Vec a1 = stage(q, v, 0, out1);
  const Vec v2 = v + half * a1;
  trial(half, out1);
  const Vec a2 = stage(q + half * v, v2, 1, o2.data());
  const Vec v3 = v + half * a2;
  trial(half, o2.data());
  const Vec a3 = stage(q + half * v2, v3, 1, o3.data());
  const Vec v4 = v + h * a3;
  trial(h, o3.data());
  const Vec a4 = stage(q + h * v3, v4, 2, o4.data());
  if (theta) {
    const auto k = [&](const double* out) { return Eigen::Map<const Vec>(out + 5 * n, nw); };
    const Vec increment = 6.0 / 6 * (k(out1) + 2 * k(o2.data()) + 2 * k(o3.data()) + k(o4.data()));
    Eigen::Map<Vec>(theta, nw) = x0 + h / 6 * increment;
    project();
  }
  q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4);
  v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
}

// Frobenius norm, summed in order (network_kernels.frobenius).
double frobenius(const double* x, Eigen::Index size) {
  double total = 0.0;
  for (Eigen::Index i = 0; i < size; ++i) total += x[i] * x[i];
  return std::sqrt(total);
}

// A step the run's safety limits stop (simulation.kernels.breach, the weight norms, the
// contact force bound), checked as the Python loop checks it.
bool Controller::breaks(const Vec& q, const Vec& v, const double* tau, const double* norms,
                        const double* force) const {
  double total = 0.0;
  for (Eigen::Index i = 0; i < q.size(); ++i) total += q[i];
  for (Eigen::Index i = 0; i < v.size(); ++i) total += v[i];
  for (Eigen::Index i = 0; i < v.size(); ++i) total += tau[i];
  if (!std::isfinite(total)) return true;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::abs(tau[i]) > max_torque || std::abs(v[i]) > max_velocity) return true;
    if (effort.size() > 0 && std::abs(tau[i]) - effort[i] * (1.0 + 1e-9) > 0.0) return true;
  }
  for (int i = 0; theta != nullptr && i < 2; ++i)
    if (!std::isfinite(norms[i]) || norms[i] > max_weight_norm) return true;
  for (Eigen::Index i = 0; i < max_force.size(); ++i)
    if (force[i] > max_force[i]) return true;
  return false;
}

// The closed loop in C++ (hybridnn.simulation.compiled_loop): each period, the plant's
// contact at (q, v), the controller's sampled step (HybridController.step: evaluate with the
// rate limit, then the weights' Euler step and norm bound, the last command, the force
// integral, the touch latch) and the plant's RK4 steps under the held torque.
// refs, per step: t, s, s', Fd and its two rates (p each), xd and its two rates (nx each).
// state: armed, the integral, engaged (p each), has_last, the last command (nv); updated.
// log, per step (log_size()): q, q', x, the tool's position (3), F, tau, saturated, r,
// cond J, the damping, the null-space drift, |W|, |V|, the controller's time [us].
// times: each step's whole time [us]. Returns the steps made: fewer where a step broke the
// safety limits (that step logged), at which the loop stops.
long Controller::run(void* plant, Vec& q, Vec& v, long steps, long substeps, const double* refs,
                     double* state, double* log, double* times) {
  const Eigen::Index nq = model.nq, n = model.nv, ref_size = 3 + 3 * p + 3 * nx;
  double *armed = state, *value = state + p, *engaged = state + 2 * p, *last = state + 3 * p + 1;
  Vec in(input_size()), out(output_size()), contact(p + 9), q_next(nq), v_next(n);
  const Eigen::Index nw = weights(), nW = (hidden + 1) * n;
  const double zero_offsets[3] = {0.0, 0.0, 0.0};
  for (long k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const double* r = refs + k * ref_size;
    hybridnn_plant_contact(plant, q.data(), v.data(), 0.0, contact.data());
    const auto t1 = std::chrono::steady_clock::now();
    fill(in.data(), q, v, contact.data(), r, state, true);
    evaluate(in.data(), out.data());
    const double* tau = out.data() + 3 * n;
    if (theta != nullptr) {  // the weights' Euler step, then the norm bound (Network.advance)
      Eigen::Map<Vec>(theta, nw) += period * Eigen::Map<const Vec>(out.data() + 5 * n, nw);
      project();
    }
    const double* fd = r + 3;
    const double* x = out.data() + 5 * n + nw;
    const bool cut = x[nx + 3] != 0.0;
    std::copy(tau, tau + n, last);  // CommandLimits.record
    state[3 * p] = 1.0;
    for (Eigen::Index i = 0; integral && i < p; ++i) {  // ForceIntegral.record
      const double F = contact[i], error = F - fd[i];
      engaged[i] = F > 0.0 && (engaged[i] != 0.0 || std::abs(error) <= band[i]) ? 1.0 : 0.0;
      if (engaged[i] != 0.0 && !cut)
        value[i] = std::min(std::max(value[i] + period * error, -bound[i]), bound[i]);
    }
    for (Eigen::Index i = 0; i < offsets.size(); ++i) {  // TouchCap.record (touch_latch)
      if (contact[i] > 0.0) {
        if (fd[i] - contact[i] <= release[i]) armed[i] = 0.0;
      } else {
        double gap = offsets[i];
        for (Eigen::Index j = 0; j < nx; ++j) gap -= normals(i, j) * x[j];
        if (gap > free_gap) armed[i] = 1.0;
      }
    }
    const double norms[2] = {theta ? frobenius(theta, nW) : 0.0,
                             theta ? frobenius(theta + nW, nw - nW) : 0.0};
    const auto t2 = std::chrono::steady_clock::now();
    double* row = log + k * log_size();
    const auto put = [&row](const double* from, Eigen::Index size) {
      row = std::copy(from, from + size, row);
    };
    put(q.data(), nq), put(v.data(), n), put(x, nx), put(contact.data() + p + 6, 3);
    put(contact.data(), p), put(tau, n), *row++ = cut ? 1.0 : 0.0, put(out.data() + 2 * n, n);
    put(x + nx, 3), put(norms, 2);
    *row = std::chrono::duration<double, std::micro>(t2 - t1).count();
    for (long j = 0; j < substeps; ++j) {
      hybridnn_plant_step(plant, q.data(), v.data(), tau, period / substeps, zero_offsets,
                          q_next.data(), v_next.data());
      q.swap(q_next);
      v.swap(v_next);
    }
    times[k] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                   .count();
    if (breaks(q, v, tau, norms, contact.data())) return k + 1;
  }
  return steps;
}

}  // namespace
