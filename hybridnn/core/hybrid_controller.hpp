// hybridnn's compiled core: the hybrid controller, its settings and its evaluation.
//
// The same arithmetic as hybridnn.control.hybrid.HybridController.evaluate on its fused path:
// the kinematic pass (RobotModel.task_kinematics: J, J' in LOCAL_WORLD_ALIGNED axes, the tool
// pose), the reference kernel (kernels.hybrid_reference: v_f, v_x and their rates, the touch
// cap, the force integral, the orientation error, the damped J+ and its rate, qr', qr'', r), the
// model's h = M qr'' + C qr' + G by two RNEA passes (RobotModel.h, polarization) and its joint
// friction, and the command kernel (kernels.hybrid_command: the network and Eq. 38, J^T F,
// the limits). The settings are one named struct (ControllerSettings, settings.hpp), the
// inputs and outputs too (Inputs, Evaluation); bindings.cpp binds them field by field.
#pragma once

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include "pinocchio_headers.hpp"

#include <memory>
#include <stdexcept>
#include <string>

#include "core.hpp"
#include "hybrid_math.hpp"

namespace hybridnn {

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

// A matrix of (rows, cols), or empty where allowed: else std::invalid_argument naming it.
inline void check_shape(const Mat& a, Eigen::Index rows, Eigen::Index cols, const char* name,
                        bool empty) {
  if ((empty && a.size() == 0) || (a.rows() == rows && a.cols() == cols)) return;
  throw std::invalid_argument(std::string("the core's setting ") + name + ": expected (" +
                              std::to_string(rows) + ", " + std::to_string(cols) + "), got (" +
                              std::to_string(a.rows()) + ", " + std::to_string(a.cols()) + ")");
}

inline void check_size(const Vec& a, Eigen::Index size, const char* name, bool empty) {
  if ((empty && a.size() == 0) || a.size() == size) return;
  throw std::invalid_argument(std::string("the core's setting ") + name + ": expected " +
                              std::to_string(size) + " entries, got " + std::to_string(a.size()));
}

struct Controller {
  pinocchio::Model model;
  pinocchio::Data data;
  std::unique_ptr<DynamicsModel> dynamics;  // null: no model (the network alone)
  pinocchio::FrameIndex frame = 0;
  Eigen::Index m = 3, nx = 3, p = 1;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6, Jdot6;
  Projection projection;
  ControllerSettings s;
  Vec max_change;  // torque_rate_limit * period (the rate limit per period)
  double free_gap = 0.0;
  NetworkSettings net;
  double* theta = nullptr;  // the network's weights (W then V, row-major), the caller's
  Eigen::Index n_in = 0, hidden = 0;
  Inputs last_inputs;  // the last evaluation's, for timing

  Controller(const std::string& serialized, int frame_id, int rows, int position_rows)
      : m(rows), nx(position_rows) {
    model.loadFromString(serialized);
    data = pinocchio::Data(model);
    if (frame_id < 0 || static_cast<std::size_t>(frame_id) >= model.frames.size())
      throw std::invalid_argument("the tool frame is not in the controller's model");
    if (rows < 1 || rows > 6 || position_rows < 1 || position_rows > std::min(rows, 3))
      throw std::invalid_argument("the task's rows: 1 <= nx <= min(m, 3), m <= 6");
    frame = static_cast<pinocchio::FrameIndex>(frame_id);
    J6.setZero(6, model.nv);
    Jdot6.setZero(6, model.nv);
  }

  bool pose() const { return m == nx + 3; }  // the task's last three rows: the orientation

  // The settings, checked against the model's and the task's sizes.
  void configure(const ControllerSettings& settings) {
    const Eigen::Index n = model.nv, q = model.nq, planes = settings.K.rows();
    if (planes < 1 || planes > m) throw std::invalid_argument("K: (p, m) with 1 <= p <= m");
    check_shape(settings.K, planes, m, "K", false);
    check_shape(settings.K_plus, m, planes, "K_plus", false);
    check_shape(settings.K_minus, m, m, "K_minus", false);
    check_shape(settings.K_plus_rate, m, planes, "K_plus_rate", true);
    check_shape(settings.K_minus_rate, m, m, "K_minus_rate", true);
    check_shape(settings.normals, planes, m, "normals", false);
    check_shape(settings.Kd, n, n, "Kd", false);
    check_shape(settings.orientation, 3, 3, "orientation", true);
    check_size(settings.offsets, planes, "offsets", true);
    check_size(settings.release, planes, "release", true);
    check_size(settings.band, planes, "band", settings.ki == 0.0);
    check_size(settings.bound, planes, "bound", settings.ki == 0.0);
    check_size(settings.torque_limit, n, "torque_limit", true);
    check_size(settings.torque_rate_limit, n, "torque_rate_limit", true);
    check_size(settings.rest, q, "rest", false);
    check_size(settings.joint_damping, n, "joint_damping", true);
    check_size(settings.joint_coulomb, n, "joint_coulomb", true);
    if (settings.offsets.size() > 0 && settings.release.size() != planes)
      throw std::invalid_argument("the core's setting release: one per plane with a touch cap");
    if (settings.K_plus_rate.size() > 0 && settings.K_minus_rate.size() == 0)
      throw std::invalid_argument("the core's setting K_minus_rate: it goes with K_plus_rate");
    s = settings;
    p = planes;
    max_change = s.torque_rate_limit.size() > 0 ? Vec(s.torque_rate_limit * s.period) : Vec();
  }

  Eigen::Index weights() const { return theta ? (hidden + 1) * model.nv + (n_in + 1) * hidden : 0; }

  void evaluate(const Inputs& in, Evaluation& out);
  void check(const Inputs& in) const;
  void fill(Inputs& in, const Vec& q, const Vec& v, const Contact& contact, const References& r,
            Eigen::Index row, const LoopState& state, bool rated, bool measured_wrench);
  void project();
  void continuous(Plant& plant, Vec& q, Vec& v, double h, const References& refs,
                  const double* offsets, const LoopState& state, bool measured_wrench,
                  Evaluation& out1);
  long run(Plant& plant, Vec& q, Vec& v, long substeps, const References& refs,
           LoopState& state, const LoopLimits& limits, LoopLog& log);
  bool breaks(const Vec& q, const Vec& v, const Vec& tau, const double* norms,
              const Vec& force, const LoopLimits& limits) const;
};

// Each input's size against the model, the task and the settings (std::invalid_argument).
inline void Controller::check(const Inputs& in) const {
  const Eigen::Index n = model.nv;
  const auto need = [](const Vec& a, Eigen::Index size, const char* name) {
    if (a.size() != size)
      throw std::invalid_argument(std::string("the core's input ") + name + ": expected " +
                                  std::to_string(size) + " entries, got " +
                                  std::to_string(a.size()));
  };
  need(in.q, model.nq, "q"), need(in.v, n, "v"), need(in.force, p, "force");
  need(in.fd, p, "fd"), need(in.fd_rate, p, "fd_rate"), need(in.fd_accel, p, "fd_accel");
  need(in.xd, nx, "xd"), need(in.xd_rate, nx, "xd_rate"), need(in.xd_accel, nx, "xd_accel");
  if (in.wrench.size() != 0) need(in.wrench, 6, "wrench");
  if (pose() && (in.Rd.rows() != 3 || in.Rd.cols() != 3))
    throw std::invalid_argument("the core's input Rd: a pose task's (3, 3)");
  if (in.omega_d.size() != 0 || in.alpha_d.size() != 0)
    need(in.omega_d, 3, "omega_d"), need(in.alpha_d, 3, "alpha_d");
  if (s.posture_gain > 0.0) need(in.qd_dot, n, "qd_dot"), need(in.qd_ddot, n, "qd_ddot");
  if (s.offsets.size() > 0) need(in.armed, p, "armed");
  if (s.ki > 0.0) need(in.integral, p, "integral");
  if (in.last.size() != 0) need(in.last, n, "last");
}

// One evaluation (HybridController.evaluate): the references and qr', qr'', the model's and the
// network's h_hat, the command within its limits, the weight rates of Eq. (38).
inline void Controller::evaluate(const Inputs& in, Evaluation& out) {
  const Eigen::Index nq = model.nq, n = model.nv;
  const Vec& q = in.q;
  const Vec& v = in.v;
  const Vec& force = in.force;
  const bool integral = s.ki > 0.0, posture = s.posture_gain > 0.0;
  const bool moving = in.omega_d.size() > 0;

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
  Vec F_dot = s.K * xdot;
  for (Eigen::Index i = 0; i < p; ++i)
    if (!(force[i] > 0.0)) F_dot[i] = 0.0;
  Vec vf = in.fd_rate - s.lam * (force - in.fd);
  Vec vf_dot = in.fd_accel - s.lam * (F_dot - in.fd_rate);
  touch_cap(vf, vf_dot, s.K, x, xdot, force, s.offsets, s.touch_speed, s.braking,
            in.armed.data());
  // After the cap: lambda k_i I, the part of v_f the arm did not follow (ForceIntegral); I
  // steps once a period, so v_f' has no share of it.
  if (integral) vf = vf - s.lam * s.ki * in.integral;
  Vec vx = Vec::Zero(m), vx_dot = Vec::Zero(m);
  vx.head(nx) = in.xd_rate - s.lam * (x - in.xd);
  vx_dot.head(nx) = in.xd_accel - s.lam * (xdot.head(nx) - in.xd_rate);
  if (pose()) {
    const Eigen::Matrix3d Rd = in.Rd;
    const Eigen::Matrix3d E = R * Rd.transpose();
    const Eigen::Vector3d e_R = log3(E);
    const Eigen::Matrix3d D = jlog3_of(e_R) * E.transpose();
    const Eigen::Vector3d omega = xdot.tail<3>();
    vx.tail<3>() = -s.lam * e_R;
    vx_dot.tail<3>() = -s.lam * (D * omega);
    if (moving) {
      const Eigen::Vector3d w_d = E * Eigen::Vector3d(in.omega_d);
      vx.tail<3>() += w_d;
      vx_dot.tail<3>() += omega.cross(w_d) + E * Eigen::Vector3d(in.alpha_d) + s.lam * (D * w_d);
    }
  }
  projection.compute(J, Jdot, s.threshold, s.max_damping);
  const auto& P = projection;
  const Vec u = s.K_plus * vf + s.K_minus * vx;
  Vec du = s.K_plus * vf_dot + s.K_minus * vx_dot;
  if (s.K_plus_rate.size() > 0) du = du + s.K_plus_rate * vf + s.K_minus_rate * vx;
  Vec qr_dot = P.Jp * u;
  Vec qr_ddot = P.Jp_dot * u + P.Jp * du;
  if (posture) {
    qr_dot = qr_dot + P.Jm * in.qd_dot;
    qr_ddot = qr_ddot + P.Jm_dot * in.qd_dot + P.Jm * in.qd_ddot;
  }
  if (in.s < 1.0) {
    qr_ddot = in.s * qr_ddot + in.s_dot * qr_dot;
    qr_dot = in.s * qr_dot;
  }
  double drift = 0.0;
  if (n > m) drift = posture ? (P.Jm * (v - in.qd_dot)).norm() : (P.Jm * v).norm();
  const Vec r = v - qr_dot;

  // h_hat: the model's (RobotModel.h) and its joint friction at qr', plus the network's.
  Vec h_hat = dynamics ? dynamics->h(q, v, qr_dot, qr_ddot) : Vec::Zero(n);
  if (s.joint_damping.size() > 0) h_hat += s.joint_damping.cwiseProduct(qr_dot);
  if (s.joint_coulomb.size() > 0)
    h_hat += s.joint_coulomb.cwiseProduct((qr_dot / s.joint_slip).array().tanh().matrix());
  out.state_rate.resize(weights());
  if (theta != nullptr) {
    const Eigen::Map<const RowMat> W(theta, hidden + 1, n), V(theta + (hidden + 1) * n, n_in + 1,
                                                               hidden);
    Vec y_aug(1 + n + p + nq + n), y, sigma_aug;
    y_aug << 1.0, r, force, q, v;
    h_hat += forward_pass(W, V, y_aug, net, y, sigma_aug);
    tuning_rates(W, V, y, sigma_aug, r, net, out.state_rate.data());
  }
  // The command (kernels.hybrid_command): Eq. (2), (28) within the limits.
  const bool wrench = s.wrench_feedforward && in.wrench.size() > 0;
  const Vec tau_e = wrench ? Vec(J.transpose() * in.wrench.head(m))
                           : Vec(J.transpose() * (s.normals.transpose() * force));
  Vec tau = tau_e + h_hat - s.Kd * r;
  const bool rated = in.last.size() > 0;
  const bool cut = limit_command(tau, rated ? in.last.data() : nullptr, max_change,
                                 s.torque_limit);
  if (cut) out.state_rate.setZero();
  out.qr_dot = qr_dot;
  out.qr_ddot = qr_ddot;
  out.r = r;
  out.tau = tau;
  out.h_hat = h_hat;
  out.x = x;
  out.condition = P.condition;
  out.damping = P.mu;
  out.nullspace_error = drift;
  out.saturated = cut;
}

// The evaluation's inputs at (q, v): the plant's contact, one row of references, the state
// (the last command only where rated), the measured wrench where the sensor gives it.
inline void Controller::fill(Inputs& in, const Vec& q, const Vec& v, const Contact& contact,
                             const References& r, Eigen::Index row, const LoopState& state,
                             bool rated, bool measured_wrench) {
  const Eigen::Index n = model.nv;
  in.s = r.s[row], in.s_dot = r.s_dot[row];
  in.q = q, in.v = v, in.force = contact.force;
  if (measured_wrench)
    in.wrench = contact.wrench;
  else
    in.wrench.resize(0);
  in.fd = r.fd.row(row).transpose(), in.fd_rate = r.fd_rate.row(row).transpose();
  in.fd_accel = r.fd_accel.row(row).transpose(), in.xd = r.xd.row(row).transpose();
  in.xd_rate = r.xd_rate.row(row).transpose(), in.xd_accel = r.xd_accel.row(row).transpose();
  in.Rd = s.orientation;
  in.omega_d.resize(0), in.alpha_d.resize(0);
  if (s.posture_gain > 0.0) {
    in.qd_dot.resize(n);
    pinocchio::difference(model, s.rest, q, in.qd_dot);
    in.qd_dot *= -s.posture_gain;
    in.qd_ddot = -s.posture_gain * v;
  }
  in.armed = state.armed, in.integral = state.integral;
  if (rated && state.has_last)
    in.last = state.last;
  else
    in.last.resize(0);
}

// Each weight matrix scaled back onto its norm bound, if any (Network.project).
inline void Controller::project() {
  const Eigen::Index nW = (hidden + 1) * model.nv, nw = weights();
  for (auto [at, size] : {std::pair{theta, nW}, std::pair{theta + nW, nw - nW}}) {
    Eigen::Map<Vec> M(at, size);
    const double norm = M.norm();
    if (net.max_norm > 0.0 && norm > net.max_norm) M *= net.max_norm / norm;
  }
}

}  // namespace hybridnn
