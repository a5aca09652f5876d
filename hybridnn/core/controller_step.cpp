// hybridnn's compiled core: the hybrid controller's evaluation (Eq. 2, 24-28, 38) in one call.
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

extern "C" {
void hybridnn_plant_contact(void* plant, const double* q, const double* v, double offset,
                            double* out);
void hybridnn_plant_step(void* plant, const double* q, const double* v, const double* tau,
                         double dt, const double* offsets, double* q_out, double* v_out);
void hybridnn_plant_acceleration(void* plant, const double* q, const double* v,
                                 const double* tau, double offset, double* a_out);
}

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

extern "C" {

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
