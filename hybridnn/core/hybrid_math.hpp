// hybridnn's compiled core: the hybrid controller's arithmetic, on Eigen alone.
//
// The same arithmetic as the Python reference, function by function:
//   projection       hybridnn.control.decomposition.projection (Eq. 9, 11 and their rates)
//   reference_rates  hybridnn.control.decomposition.reference_rates (Eq. 24, 48-49)
//   touch_cap        hybridnn.control.kernels._touch_cap
//   log3, jlog3_of   hybridnn.model.rotations (the pose task's orientation error)
//   forward_pass     hybridnn.control.network_kernels.forward_pass (Eq. 20-23)
//   tuning_rates     hybridnn.control.network_kernels.tuning_rates (Eq. 38)
//   limit_command    hybridnn.control.shaping.limit_command
// The Python functions stay the readable reference; tests/test_core.py holds the two equal.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

#include "settings.hpp"

namespace hybridnn {
// A task-space matrix (m <= 6 rows and columns): on the stack, no allocation.
using TaskMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;

// mu^2 of the damped J+ for the smallest singular value of J (Damping.mu2).
inline double damping_squared(double smallest, double threshold, double max_damping) {
  if (smallest >= threshold || threshold == 0.0) return 0.0;
  const double ratio = smallest / threshold;
  return max_damping * max_damping * (1.0 - ratio * ratio);
}

// J+, J- (Eq. 9, 11), their exact rates, cond J and the damping mu, from one symmetric
// eigendecomposition of J J^T; a square undamped J has J+ = J^-1 and no null space.
struct Projection {
  Mat Jp, Jm, Jp_dot, Jm_dot;
  double condition = 0.0, mu = 0.0;

  void compute(const Mat& J, const Mat& Jdot, double threshold, double max_damping) {
    const Eigen::Index m = J.rows(), n = J.cols();
    const TaskMat S = J * J.transpose();
    const Eigen::SelfAdjointEigenSolver<TaskMat> eigen(S);
    const auto& eig = eigen.eigenvalues();
    const TaskMat& vec = eigen.eigenvectors();
    const double smin = std::sqrt(std::max(eig[0], 0.0));
    const double smax = std::sqrt(std::max(eig[m - 1], 0.0));
    const double mu2 = damping_squared(smin, threshold, max_damping);
    const TaskMat A = vec * (eig.array() + mu2).inverse().matrix().asDiagonal() * vec.transpose();
    Jp = J.transpose() * A;  // Eq. (9)
    if (m == n && mu2 == 0.0) {
      Jp_dot = -(Jp * Jdot) * Jp;
      Jm.setZero(n, n);
      Jm_dot.setZero(n, n);
    } else {
      const TaskMat JdJt = Jdot * J.transpose();
      Jp_dot = Jdot.transpose() * A - (Jp * (JdJt + JdJt.transpose())) * A;
      Jm = Mat::Identity(n, n) - Jp * J;  // Eq. (11)
      Jm_dot = -(Jp_dot * J + Jp * Jdot);
    }
    condition = smin > 0.0 ? smax / smin : std::numeric_limits<double>::infinity();
    mu = std::sqrt(mu2);
  }
};

// The approach and the first touch at a bounded speed: v_f capped in place (TouchCap).
inline void touch_cap(Vec& vf, Vec& vf_dot, const Mat& K, const Vec& x, const Vec& xdot,
                      const Vec& force, const Vec& offsets, double touch_speed, double braking,
                      const double* armed) {
  const Eigen::Index nx = x.size();
  for (Eigen::Index i = 0; i < offsets.size(); ++i) {
    const double k = std::sqrt(K.row(i).head(nx).squaredNorm());
    double cap = 0.0, cap_dot = 0.0;
    if (force[i] > 0.0) {  // loading after the touch: at the touch speed, until released
      if (armed[i] == 0.0) continue;
      cap = k * touch_speed;
    } else {  // free space: brake toward the touch speed over the gap left
      const double reach = K.row(i).head(nx).dot(x);
      const double g = std::max(offsets[i] - reach / k, 0.0);
      if (g == 0.0 && armed[i] == 0.0) continue;  // at rest on the surface
      const double speed = std::sqrt(touch_speed * touch_speed + 2.0 * braking * g);
      cap = k * speed;
      cap_dot = g > 0.0 ? -braking * K.row(i).head(nx).dot(xdot.head(nx)) / speed : 0.0;
    }
    if (vf[i] > cap) {
      vf[i] = cap;
      vf_dot[i] = cap_dot;
    }
  }
}

// log3(R): the rotation vector theta a, accurate at every angle (rotations.log3).
inline Eigen::Vector3d log3(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double c = 0.5 * (R(0, 0) + R(1, 1) + R(2, 2) - 1.0);
  const double s2 = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);  // 2 sin(theta)
  const double theta = std::atan2(0.5 * s2, c);
  if (theta < 1e-5) return (0.5 + theta * theta / 12.0) * w;
  if (theta < M_PI - 1e-3) return (theta / s2) * w;
  int k = 0;  // the axis' largest component, from the diagonal
  for (int i = 1; i < 3; ++i)
    if (R(i, i) > R(k, k)) k = i;
  Eigen::Vector3d axis;
  axis[k] = std::sqrt(std::max((R(k, k) - c) / (1.0 - c), 0.0));
  if (w[k] < 0.0) axis[k] = -axis[k];
  for (int j = 0; j < 3; ++j)
    if (j != k) axis[j] = 0.5 * (R(k, j) + R(j, k)) / ((1.0 - c) * axis[k]);
  return (theta / std::sqrt(axis.dot(axis))) * axis;
}

// Jlog3 from the rotation vector w = log3(R) (rotations.jlog3_of).
inline Eigen::Matrix3d jlog3_of(const Eigen::Vector3d& w) {
  const double theta = std::sqrt(w.dot(w));
  double alpha;
  if (theta < 1e-4) {
    alpha = 1.0 / 12.0 + theta * theta / 720.0;
  } else {
    const double half = 0.5 * theta;
    alpha = 1.0 / (theta * theta) - std::cos(half) / (2.0 * theta * std::sin(half));
  }
  Eigen::Matrix3d S;
  S << 0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0;
  return Eigen::Matrix3d::Identity() + 0.5 * S + alpha * (S * S);
}

// The network's settings (NetworkKernel, settings.hpp): empty matrices stand for none.
using NetworkGains = NetworkSettings;

// Gamma W^T sigma(V^T y) at y_aug (Eq. 20-23); y (scaled) and sigma_aug kept for the rates.
inline Vec forward_pass(const Eigen::Ref<const RowMat>& W, const Eigen::Ref<const RowMat>& V,
                        const Vec& y_aug, const NetworkGains& g, Vec& y, Vec& sigma_aug) {
  y = g.scale_aug.size() > 0 ? Vec(y_aug.cwiseProduct(g.scale_aug)) : y_aug;
  sigma_aug.resize(V.cols() + 1);
  sigma_aug[0] = 1.0;
  sigma_aug.tail(V.cols()) = (0.5 * (1.0 + (0.5 * (V.transpose() * y)).array().tanh())).matrix();
  Vec out = W.transpose() * sigma_aug;
  if (g.gamma.size() > 0) out = g.gamma * out;
  return out;
}

// W' then V' of Eq. (38), row-major into rate (W.size() + V.size() entries).
inline void tuning_rates(const Eigen::Ref<const RowMat>& W, const Eigen::Ref<const RowMat>& V,
                         const Vec& y, const Vec& sigma_aug, Vec r, const NetworkGains& g,
                         double* rate) {
  RowMat gW = sigma_aug * r.transpose();
  if (g.gamma.size() > 0) r = g.gamma * r;  // the input layer sees Gamma r
  const auto hidden = sigma_aug.tail(V.cols()).array();
  const Vec back = (hidden * (1.0 - hidden) * (W.bottomRows(V.cols()) * r).array()).matrix();
  RowMat gV = y * back.transpose();
  if (g.law != 0 && g.kappa > 0.0) {
    const double k = g.kappa * (g.law == 2 ? std::sqrt(r.dot(r)) : 1.0);
    gW += k * W;
    gV += k * V;
  }
  Eigen::Map<RowMat> dW(rate, W.rows(), W.cols());
  Eigen::Map<RowMat> dV(rate + W.size(), V.rows(), V.cols());
  if (g.Fw.size() == 0)
    dW = -g.fw * gW;
  else
    dW = -g.Fw * gW;
  if (g.Gv.size() == 0)
    dV = -g.gv * gV;
  else
    dV = -g.Gv * gV;
}

// tau within last +- max_change (when rated) then +- torque_limit (if any); whether cut.
inline bool limit_command(Vec& tau, const double* last, const Vec& max_change,
                          const Vec& torque_limit) {
  const Vec before = tau;
  if (last != nullptr && max_change.size() > 0)
    for (Eigen::Index i = 0; i < tau.size(); ++i)
      tau[i] = std::min(std::max(tau[i], last[i] - max_change[i]), last[i] + max_change[i]);
  if (torque_limit.size() > 0)
    for (Eigen::Index i = 0; i < tau.size(); ++i)
      tau[i] = std::min(std::max(tau[i], -torque_limit[i]), torque_limit[i]);
  return (tau.array() != before.array()).any();
}

}  // namespace hybridnn
