// hybridnn's compiled core: the named settings, inputs and outputs of its calls, on Eigen alone.
//
// Each struct is bound to Python field by field (bindings.cpp); ControllerSettings has the
// fields of hybridnn.control.settings.ControllerSettings, by name. Empty vectors and matrices
// stand for "none".
#pragma once

#include <Eigen/Dense>

#include <limits>

namespace hybridnn {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The hybrid controller's constant settings (hybridnn.control.settings.ControllerSettings).
struct ControllerSettings {
  Mat K, K_plus, K_minus, K_plus_rate, K_minus_rate, normals;
  double lam = 1.0, threshold = 0.0, max_damping = 0.0;
  Vec offsets;  // the touch cap's planes (empty: no cap)
  double touch_speed = 0.0, braking = 1.0;
  Vec release;
  double ki = 0.0;  // the force integral (0: none)
  Vec band, bound;
  Mat Kd;
  Vec torque_limit, torque_rate_limit;
  double period = 1e-3;
  Mat orientation;  // the constant desired rotation of a pose task (the loops'), or empty
  double posture_gain = 0.0;
  Vec rest;
  Vec joint_damping, joint_coulomb;
  double joint_slip = 1.0;
  bool wrench_feedforward = true;
};

// The network's gains (hybridnn.control.network_kernels.NetworkKernel) and its norm bound.
struct NetworkSettings {
  Vec scale_aug;  // the input scale with the bias entry, or empty
  Mat gamma;      // the output gain, or empty
  double fw = 0.0, gv = 0.0;
  Mat Fw, Gv;    // matrix rates, or empty (the scalars fw, gv)
  int law = 0;   // 0 the paper's Eq. (38), 1 sigma-, 2 e-modification
  double kappa = 0.0;
  double max_norm = 0.0;  // each weight matrix's norm bound (0: none)
};

// One evaluation's inputs (hybridnn.control.hybrid.HybridController.evaluate).
struct Inputs {
  double s = 1.0, s_dot = 0.0;  // the soft start
  Vec q, v, force, wrench;      // the measurement (wrench: empty, or the measured 6)
  Vec fd, fd_rate, fd_accel, xd, xd_rate, xd_accel;  // the references
  Mat Rd;                       // a pose task's desired rotation (3, 3)
  Vec omega_d, alpha_d;         // its rates where it moves, or empty
  Vec qd_dot, qd_ddot;          // the posture's, or empty
  Vec armed, integral;          // the touch latch (with a cap) and the force integral
  Vec last;                     // the previous command where the rate limit acts, or empty
};

// One evaluation (hybridnn.control.hybrid_output.HybridOutput's numbers).
struct Evaluation {
  Vec qr_dot, qr_ddot, r, tau, h_hat;
  Vec state_rate;  // W' then V' (row-major), zero while the command is cut
  Vec x;           // the tool's position rows
  double condition = 0.0, damping = 0.0, nullspace_error = 0.0;
  bool saturated = false;
};

// The built-in plant's settings (hybridnn.simulation.plant.PinocchioPlant's planes, friction).
struct PlantSettings {
  RowMat points, normals;  // (p, 3)
  Vec stiffness, mu;       // (p,)
  double half = -1.0;      // a finite square's half side (negative: none)
  double slip = 1.0;       // the drag's slip speed [m/s]
  Vec joint_damping, joint_coulomb;
  double joint_slip = 1.0;
};

// The plant's contact at a state: each plane's force, the wrench on the tool, its position.
struct Contact {
  Vec force;
  Eigen::Matrix<double, 6, 1> wrench = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

// A run's safety limits (hybridnn.simulation.limits.SafetyLimits, the efforts, the force bound).
struct LoopLimits {
  double max_torque = std::numeric_limits<double>::infinity();
  double max_velocity = std::numeric_limits<double>::infinity();
  double max_weight_norm = std::numeric_limits<double>::infinity();
  Vec effort, max_force;  // per joint, per plane (empty: none)
};

// The references of a run, one row per control period (or per RK4 stage time).
struct References {
  Vec t, s, s_dot;  // time and the soft start
  RowMat fd, fd_rate, fd_accel, xd, xd_rate, xd_accel;
  Eigen::Index rows() const { return t.size(); }
};

// The controller's state between periods (its touch latch, force integral, last command).
struct LoopState {
  Vec armed, integral, engaged, last;
  bool has_last = false;
};

// A closed loop's record, one row per period made.
struct LoopLog {
  long made = 0;
  RowMat q, v, x, position, force, tau, r;
  Vec saturated, condition, damping, nullspace_error, weight_norm_W, weight_norm_V;
  Vec step_us;  // the controller's time [us]
  Vec times;    // the whole period's time [us]
};

}  // namespace hybridnn
