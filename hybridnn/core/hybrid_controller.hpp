// hybridnn's compiled core: the hybrid controller, its settings and its evaluation.
//
// The same arithmetic as hybridnn.control.hybrid.HybridController.evaluate on its fused path:
// the kinematic pass (RobotModel.task_kinematics: J, J' in LOCAL_WORLD_ALIGNED axes, the tool
// pose), the reference kernel (kernels.hybrid_reference: v_f, v_x and their rates, the touch
// cap, the force integral, the orientation error, the damped J+ and its rate, qr', qr'', r), the
// model's h = M qr'' + C qr' + G by two RNEA passes (RobotModel.h, polarization) and its joint
// friction, and the command kernel (kernels.hybrid_command: the network and Eq. 38, J^T F,
// the limits). Settings are handed over once by name (hybridnn_controller_set); each call
// reads one input buffer and writes one output buffer, whose layouts the Python side
// (hybridnn.core.controller.CoreController) writes down once.
#pragma once

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <chrono>
#include <cstring>
#include <memory>
#include <string>

#include "hybrid_math.hpp"

namespace {

using hybridnn::Mat;
using hybridnn::RowMat;
using hybridnn::Vec;
using CMap = Eigen::Map<const Vec>;

// The model whose h the controller adds: its RNEA with and without gravity.
struct DynamicsModel {
  pinocchio::Model model, no_gravity;
  pinocchio::Data data, data_no_gravity;

  explicit DynamicsModel(const std::string& serialized) {
    model.loadFromString(serialized);
    no_gravity = model;
    no_gravity.gravity.setZero();
    data = pinocchio::Data(model);
    data_no_gravity = pinocchio::Data(no_gravity);
  }

  // M a + C(q, v) w + G by polarization: rnea(q, (v + w) / 2, a) - rnea_0(q, (v - w) / 2, 0).
  Vec h(const Vec& q, const Vec& v, const Vec& w, const Vec& a) {
    const Vec s = 0.5 * (v + w), d = 0.5 * (v - w);
    const Vec first = pinocchio::rnea(model, data, q, s, a);
    return first - pinocchio::rnea(no_gravity, data_no_gravity, q, d, Vec::Zero(model.nv));
  }
};

struct Controller {
  pinocchio::Model model;
  pinocchio::Data data;
  std::unique_ptr<DynamicsModel> dynamics;  // null: no model (the network alone)
  pinocchio::FrameIndex frame = 0;
  Eigen::Index m = 3, nx = 3, p = 1;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6, Jdot6;
  hybridnn::Projection projection;
  // The settings (hybridnn_controller_set's names).
  double lam = 1.0, threshold = 0.0, max_damping = 0.0, touch_speed = 0.0, braking = 1.0;
  double ki = 0.0, joint_slip = 1.0;
  // The closed loop's (hybridnn_loop_run): the records after each step, the posture, Rd.
  double period = 1e-3, posture_gain = 0.0, free_gap = 0.0, max_norm = 0.0;
  double max_torque = 1e300, max_velocity = 1e300, max_weight_norm = 1e300;  // safety limits
  Vec rest, release, band, bound, effort, max_force;
  Mat Rd;
  bool measured_wrench = false;
  Mat K, K_plus, K_minus, K_plus_rate, K_minus_rate, normals, Kd;
  Vec offsets, torque_limit, max_change, joint_damping, joint_coulomb;
  bool orientation = false, moving = false, posture = false, integral = false;
  hybridnn::NetworkGains net;
  double* theta = nullptr;  // the network's weights (W then V, row-major), the caller's
  Eigen::Index n_in = 0, hidden = 0;

  Controller(const std::string& serialized, int frame_id, int rows, int position_rows, int planes)
      : m(rows), nx(position_rows), p(planes) {
    model.loadFromString(serialized);
    data = pinocchio::Data(model);
    frame = static_cast<pinocchio::FrameIndex>(frame_id);
    J6.setZero(6, model.nv);
    Jdot6.setZero(6, model.nv);
  }

  Eigen::Index weights() const { return theta ? (hidden + 1) * model.nv + (n_in + 1) * hidden : 0; }

  Eigen::Index input_size() const {
    const Eigen::Index nq = model.nq, nv = model.nv;
    return 4 + nq + nv + p + 6 + 3 * p + 3 * nx + (orientation ? 9 : 0) + (moving ? 6 : 0) +
           (posture ? 2 * nv : 0) + offsets.size() + (integral ? p : 0) + nv;
  }

  Eigen::Index output_size() const { return 5 * model.nv + weights() + nx + 4; }

  bool set(const std::string& name, const double* x, long rows, long cols) {
    const auto matrix = [&]() { return Mat(Eigen::Map<const RowMat>(x, rows, cols)); };
    const auto vector = [&]() { return Vec(CMap(x, rows * cols)); };
    const std::pair<const char*, double*> scalars[] = {
        {"lam", &lam},         {"threshold", &threshold}, {"max_damping", &max_damping},
        {"touch_speed", &touch_speed}, {"braking", &braking}, {"ki", &ki},
        {"joint_slip", &joint_slip},   {"fw", &net.fw},      {"gv", &net.gv},
        {"kappa", &net.kappa},         {"period", &period},   {"posture_gain", &posture_gain},
        {"free_gap", &free_gap},       {"max_norm", &max_norm},
        {"max_torque", &max_torque},   {"max_velocity", &max_velocity},
        {"max_weight_norm", &max_weight_norm}};
    for (const auto& [key, target] : scalars)
      if (name == key) return *target = x[0], true;
    const std::pair<const char*, Mat*> matrices[] = {
        {"K", &K},   {"K_plus", &K_plus}, {"K_minus", &K_minus}, {"K_plus_rate", &K_plus_rate},
        {"K_minus_rate", &K_minus_rate}, {"normals", &normals}, {"Kd", &Kd},
        {"gamma", &net.gamma}, {"Fw", &net.Fw}, {"Gv", &net.Gv}, {"Rd", &Rd}};
    for (const auto& [key, target] : matrices)
      if (name == key) return *target = matrix(), true;
    const std::pair<const char*, Vec*> vectors[] = {
        {"offsets", &offsets},         {"torque_limit", &torque_limit},
        {"max_change", &max_change},   {"joint_damping", &joint_damping},
        {"joint_coulomb", &joint_coulomb}, {"scale_aug", &net.scale_aug},
        {"rest", &rest}, {"release", &release}, {"band", &band}, {"bound", &bound},
        {"effort", &effort}, {"max_force", &max_force}};
    for (const auto& [key, target] : vectors)
      if (name == key) return *target = vector(), true;
    const std::pair<const char*, bool*> flags[] = {
        {"orientation", &orientation}, {"moving", &moving}, {"posture", &posture},
        {"integral", &integral}, {"measured_wrench", &measured_wrench}};
    for (const auto& [key, target] : flags)
      if (name == key) return *target = x[0] != 0.0, true;
    if (name == "law") return net.law = static_cast<int>(x[0]), true;
    return false;
  }

  void evaluate(const double* in, double* out);
  void fill(double* in, const Vec& q, const Vec& v, const double* contact, const double* r,
            const double* state, bool rated);
  void project();
  void continuous(void* plant, Vec& q, Vec& v, double h, const double* refs,
                  const double* offsets, const double* state, double* out1);
  long run(void* plant, Vec& q, Vec& v, long steps, long substeps, const double* refs,
           double* state, double* log, double* times);
  bool breaks(const Vec& q, const Vec& v, const double* tau, const double* norms,
              const double* force) const;
  Eigen::Index log_size() const { return model.nq + 3 * model.nv + nx + 3 + p + 1 + 6; }
};

// The input, in order: s, s', rated, has_wrench; q, q', F, the wrench (6), Fd and its two
// rates (p each), xd and its two rates (nx each); Rd (row-major) with an orientation;
// omega_d, alpha_d if it moves; qd', qd'' with a posture; armed with an approach cap; the
// force integral; the last command. The output: qr', qr'', r, tau, h_hat, the weight
// rates; x; cond J, the damping, |J- (q' - qd')|, whether the command was cut.
void Controller::evaluate(const double* in, double* out) {
  const Eigen::Index nq = model.nq, n = model.nv;
  const double s = in[0], s_dot = in[1];
  const bool rated = in[2] != 0.0, has_wrench = in[3] != 0.0;
  const double* c = in + 4;
  const auto take = [&c](Eigen::Index size) {
    const double* at = c;
    c += size;
    return at;
  };
  const CMap q(take(nq), nq), v(take(n), n), force(take(p), p);
  const double* wrench = take(6);
  const CMap fd_value(take(p), p), fd_rate(take(p), p), fd_accel(take(p), p);
  const CMap xd_value(take(nx), nx), xd_rate(take(nx), nx), xd_accel(take(nx), nx);
  const double* Rd_in = orientation ? take(9) : nullptr;
  const double* omega_in = moving ? take(3) : nullptr;
  const double* alpha_in = moving ? take(3) : nullptr;
  const double* qd_dot_in = posture ? take(n) : nullptr;
  const double* qd_ddot_in = posture ? take(n) : nullptr;
  const double* armed = take(offsets.size());
  const double* integral_in = integral ? take(p) : nullptr;
  const double* last = rated ? c : nullptr;

  // The kinematic pass (RobotModel.task_kinematics).
  pinocchio::computeJointJacobiansTimeVariation(model, data, q, v);
  pinocchio::updateFramePlacement(model, data, frame);
  J6.setZero();
  Jdot6.setZero();
  pinocchio::getFrameJacobian(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
  pinocchio::getFrameJacobianTimeVariation(model, data, frame, pinocchio::LOCAL_WORLD_ALIGNED,
                                           Jdot6);
  const Mat J = J6.topRows(m), Jdot = Jdot6.topRows(m);
  const Vec x = data.oMf[frame].translation().head(nx);
  const Eigen::Matrix3d R = data.oMf[frame].rotation();

  // The reference (kernels.hybrid_reference).
  const Vec xdot = J * v;
  Vec F_dot = K * xdot;
  for (Eigen::Index i = 0; i < p; ++i)
    if (!(force[i] > 0.0)) F_dot[i] = 0.0;
  Vec vf = fd_rate - lam * (force - fd_value);
  Vec vf_dot = fd_accel - lam * (F_dot - fd_rate);
  if (integral) {
    const CMap I(integral_in, p);
    vf = vf - ki * (force - fd_value) - lam * ki * I;
    vf_dot = vf_dot - ki * (F_dot - fd_rate);
  }
  hybridnn::touch_cap(vf, vf_dot, K, x, xdot, force, offsets, touch_speed, braking, armed);
  Vec vx = Vec::Zero(m), vx_dot = Vec::Zero(m);
  vx.head(nx) = xd_rate - lam * (x - xd_value);
  vx_dot.head(nx) = xd_accel - lam * (xdot.head(nx) - xd_rate);
  if (orientation) {
    const Eigen::Matrix3d Rd = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(Rd_in);
    const Eigen::Matrix3d E = R * Rd.transpose();
    const Eigen::Vector3d e_R = hybridnn::log3(E);
    const Eigen::Matrix3d D = hybridnn::jlog3_of(e_R) * E.transpose();
    const Eigen::Vector3d omega = xdot.tail<3>();
    vx.tail<3>() = -lam * e_R;
    vx_dot.tail<3>() = -lam * (D * omega);
    if (moving) {
      const Eigen::Vector3d w_d = E * Eigen::Map<const Eigen::Vector3d>(omega_in);
      vx.tail<3>() += w_d;
      vx_dot.tail<3>() +=
          omega.cross(w_d) + E * Eigen::Map<const Eigen::Vector3d>(alpha_in) + lam * (D * w_d);
    }
  }
  projection.compute(J, Jdot, threshold, max_damping);
  const auto& P = projection;
  const Vec u = K_plus * vf + K_minus * vx;
  Vec du = K_plus * vf_dot + K_minus * vx_dot;
  if (K_plus_rate.size() > 0) du = du + K_plus_rate * vf + K_minus_rate * vx;
  Vec qr_dot = P.Jp * u;
  Vec qr_ddot = P.Jp_dot * u + P.Jp * du;
  if (posture) {
    const CMap qd_dot(qd_dot_in, n), qd_ddot(qd_ddot_in, n);
    qr_dot = qr_dot + P.Jm * qd_dot;
    qr_ddot = qr_ddot + P.Jm_dot * qd_dot + P.Jm * qd_ddot;
  }
  if (s < 1.0) {
    qr_ddot = s * qr_ddot + s_dot * qr_dot;
    qr_dot = s * qr_dot;
  }
  double drift = 0.0;
  if (n > m) drift = posture ? (P.Jm * (v - CMap(qd_dot_in, n))).norm() : (P.Jm * v).norm();
  const Vec r = v - qr_dot;

  // h_hat: the model's (RobotModel.h) and its joint friction at qr', plus the network's.
  Vec h_hat = dynamics ? dynamics->h(q, v, qr_dot, qr_ddot) : Vec::Zero(n);
  if (joint_damping.size() > 0) h_hat += joint_damping.cwiseProduct(qr_dot);
  if (joint_coulomb.size() > 0)
    h_hat += joint_coulomb.cwiseProduct((qr_dot / joint_slip).array().tanh().matrix());
  double* rate = out + 5 * n;
  if (theta != nullptr) {
    const Eigen::Map<const RowMat> W(theta, hidden + 1, n), V(theta + (hidden + 1) * n, n_in + 1,
                                                               hidden);
    Vec y_aug(1 + n + p + nq + n), y, sigma_aug;
    y_aug << 1.0, r, force, q, v;
    h_hat += hybridnn::forward_pass(W, V, y_aug, net, y, sigma_aug);
    hybridnn::tuning_rates(W, V, y, sigma_aug, r, net, rate);
  }
  // The command (kernels.hybrid_command): Eq. (2), (28) within the limits.
  const Vec tau_e = has_wrench ? Vec(J.transpose() * CMap(wrench, m))
                               : Vec(J.transpose() * (normals.transpose() * force));
  Vec tau = tau_e + h_hat - Kd * r;
  const bool cut = hybridnn::limit_command(tau, last, max_change, torque_limit);
  if (cut) std::fill(rate, rate + weights(), 0.0);
  Eigen::Map<Vec>(out, n) = qr_dot;
  Eigen::Map<Vec>(out + n, n) = qr_ddot;
  Eigen::Map<Vec>(out + 2 * n, n) = r;
  Eigen::Map<Vec>(out + 3 * n, n) = tau;
  Eigen::Map<Vec>(out + 4 * n, n) = h_hat;
  double* tail = out + 5 * n + weights();
  Eigen::Map<Vec>(tail, nx) = x;
  tail[nx] = P.condition;
  tail[nx + 1] = P.mu;
  tail[nx + 2] = drift;
  tail[nx + 3] = cut ? 1.0 : 0.0;
}

// The evaluation's input at (q, v): the plant's contact (p forces, then the wrench), one row of
// references (t, s, s', Fd and its rates, xd and its rates), the state (armed, the integral,
// engaged, has_last, the last command; the last command only if rated).
void Controller::fill(double* in, const Vec& q, const Vec& v, const double* contact,
                      const double* r, const double* state, bool rated) {
  const Eigen::Index nq = model.nq, n = model.nv;
  double* c = in;
  c[0] = r[1], c[1] = r[2], c[2] = rated ? state[3 * p] : 0.0, c[3] = measured_wrench ? 1.0 : 0.0;
  c += 4;
  const auto put = [&c](const double* x, Eigen::Index size) { c = std::copy(x, x + size, c); };
  put(q.data(), nq), put(v.data(), n), put(contact, p), put(contact + p, 6);
  put(r + 3, 3 * p + 3 * nx);
  if (orientation) {
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = Rd;
    put(R.data(), 9);
  }
  if (posture) {
    Vec qd_dot(n);
    pinocchio::difference(model, rest, q, qd_dot);
    qd_dot *= -posture_gain;
    const Vec qd_ddot = -posture_gain * v;
    put(qd_dot.data(), n), put(qd_ddot.data(), n);
  }
  put(state, offsets.size());
  if (integral) put(state + p, p);
  if (rated) put(state + 3 * p + 1, n);
}

// Each weight matrix scaled back onto its norm bound, if any (Network.project).
void Controller::project() {
  const Eigen::Index nW = (hidden + 1) * model.nv, nw = weights();
  for (auto [at, size] : {std::pair{theta, nW}, std::pair{theta + nW, nw - nW}}) {
    Eigen::Map<Vec> M(at, size);
    const double norm = M.norm();
    if (max_norm > 0.0 && norm > max_norm) M *= max_norm / norm;
  }
}

}  // namespace
