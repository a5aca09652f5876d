// hybridnn's compiled core: the built-in plant's RK4 step on Pinocchio's C++ API.
//
// The same arithmetic as hybridnn.simulation.plant.PinocchioPlant.step's fused path (a vector
// configuration space, planes): at each of the four RK4 stages the tool's frame Jacobian
// (LOCAL_WORLD_ALIGNED) and pose, each plane's unilateral spring F_i = k_i max(n_i . (x - p_i)
// - offset, 0) (zero off a finite square), the regularised Coulomb drag
// mu_i F_i v_t / sqrt(|v_t|^2 + s^2), the joints' friction b q' + c tanh(q' / s_j), and ABA
// on tau - J^T f - tau_friction. Exposed with a C ABI (ctypes releases the GIL around each
// call). The Python functions stay the reference: tests compare the two.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <chrono>
#include <cmath>
#include <string>

namespace {

using Vec = Eigen::VectorXd;
using Map = Eigen::Map<const Eigen::VectorXd>;

struct Plant {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex frame;
  int p;
  Eigen::MatrixXd points, normals;  // (p, 3)
  Vec stiffness, mu;                // (p,)
  double half, slip;
  Vec damping, coulomb;  // (nv,) or empty
  double joint_slip;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6;

  Plant(const std::string& serialized, int frame_id) {
    model.loadFromString(serialized);
    data = pinocchio::Data(model);
    frame = static_cast<pinocchio::FrameIndex>(frame_id);
    J6.setZero(6, model.nv);
  }

  // The planes' forces (into forces, if given) and their total force on the tool, with the
  // drag along the slip (hybridnn.simulation.kernels.plane_contact); J6 and the pose at q.
  Eigen::Vector3d contact(const Vec& q, const Vec& v, double offset, double* forces) {
    J6.setZero();
    pinocchio::computeFrameJacobian(model, data, q, frame, pinocchio::LOCAL_WORLD_ALIGNED, J6);
    pinocchio::updateFramePlacement(model, data, frame);
    const Eigen::Vector3d x = data.oMf[frame].translation();
    const Eigen::Vector3d xdot = J6.topRows<3>() * v;
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (int i = 0; i < p; ++i) {
      const Eigen::Vector3d n = normals.row(i).transpose();
      const Eigen::Vector3d d = x - points.row(i).transpose();
      const double along_n = n.dot(d);
      double depth = along_n - offset;
      if (half >= 0.0 && (d - along_n * n).cwiseAbs().maxCoeff() > half) depth = 0.0;
      const double F = stiffness[i] * std::max(depth, 0.0);
      if (forces != nullptr) forces[i] = F;
      f += F * n;
      if (mu[i] != 0.0 && F > 0.0) {
        const Eigen::Vector3d s = xdot - n.dot(xdot) * n;
        f += (mu[i] * F / std::sqrt(s.dot(s) + slip * slip)) * s;
      }
    }
    return f;
  }

  // q'' at (q, v) under tau with the surface displaced by offset (one RK4 stage).
  Vec stage(const Vec& q, const Vec& v, const Vec& tau, double offset) {
    const Eigen::Vector3d f = contact(q, v, offset, nullptr);
    const auto J = J6.topRows<3>();
    Vec friction = Vec::Zero(model.nv);
    if (damping.size() > 0) friction += damping.cwiseProduct(v);
    if (coulomb.size() > 0)
      for (int j = 0; j < model.nv; ++j) friction[j] += coulomb[j] * std::tanh(v[j] / joint_slip);
    const Vec drive = tau - (J.transpose() * f + friction);
    pinocchio::aba(model, data, q, v, drive);
    return data.ddq;
  }
};

}  // namespace

extern "C" {

// A plant: the model serialised by pinocchio.Model.saveToString, the tool frame, the planes
// (points, normals row-major (p, 3)), their stiffness and mu, the finite square's half side
// (negative: none), the drag's slip speed, the joints' damping and Coulomb friction (null:
// none) and their slip speed. Returns null if the model does not load.
void* hybridnn_plant_new(const char* model, long length, int frame, int p, const double* points,
                         const double* normals, const double* stiffness, const double* mu,
                         double half, double slip, const double* damping, const double* coulomb,
                         double joint_slip) {
  try {
    auto* plant = new Plant(std::string(model, static_cast<size_t>(length)), frame);
    const int nv = plant->model.nv;
    plant->p = p;
    plant->points = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        points, p, 3);
    plant->normals = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        normals, p, 3);
    plant->stiffness = Eigen::Map<const Vec>(stiffness, p);
    plant->mu = Eigen::Map<const Vec>(mu, p);
    plant->half = half;
    plant->slip = slip;
    if (damping) plant->damping = Eigen::Map<const Vec>(damping, nv);
    if (coulomb) plant->coulomb = Eigen::Map<const Vec>(coulomb, nv);
    plant->joint_slip = joint_slip;
    return plant;
  } catch (...) {
    return nullptr;
  }
}

void hybridnn_plant_free(void* plant) { delete static_cast<Plant*>(plant); }

int hybridnn_plant_nv(void* plant) { return static_cast<Plant*>(plant)->model.nv; }

// q'' at (q, v) under tau, the surface displaced by offset (one RK4 stage's), into a_out.
void hybridnn_plant_acceleration(void* handle, const double* q, const double* v,
                                 const double* tau, double offset, double* a_out) {
  auto& P = *static_cast<Plant*>(handle);
  const int n = P.model.nv;
  Eigen::Map<Vec>(a_out, n) = P.stage(Map(q, n), Map(v, n), Map(tau, n), offset);
}

// The contact at (q, v), the surface displaced by offset: each plane's force into out[:p], the
// wrench on the tool (its force with the drag, then a zero torque) into out[p : p + 6], the
// tool's position into out[p + 6 : p + 9].
void hybridnn_plant_contact(void* handle, const double* q, const double* v, double offset,
                            double* out) {
  auto& P = *static_cast<Plant*>(handle);
  const int n = P.model.nv;
  const Eigen::Vector3d f = P.contact(Map(q, n), Map(v, n), offset, out);
  Eigen::Map<Eigen::Matrix<double, 9, 1>>(out + P.p) << f, Eigen::Vector3d::Zero(),
      P.data.oMf[P.frame].translation();
}

// One classical RK4 step of dt under a held tau; offsets: the surface's displacement at t,
// t + dt / 2 and t + dt. Writes q and v at t + dt into q_out, v_out.
void hybridnn_plant_step(void* handle, const double* q_in, const double* v_in,
                         const double* tau_in, double dt, const double* offsets, double* q_out,
                         double* v_out) {
  auto& P = *static_cast<Plant*>(handle);
  const int n = P.model.nv;
  const Vec q = Map(q_in, n), v = Map(v_in, n), tau = Map(tau_in, n);
  const double half = 0.5 * dt;
  const Vec a1 = P.stage(q, v, tau, offsets[0]);
  const Vec v2 = v + half * a1;
  const Vec a2 = P.stage(q + half * v, v2, tau, offsets[1]);
  const Vec v3 = v + half * a2;
  const Vec a3 = P.stage(q + half * v2, v3, tau, offsets[1]);
  const Vec v4 = v + dt * a3;
  const Vec a4 = P.stage(q + dt * v3, v4, tau, offsets[2]);
  Eigen::Map<Vec>(q_out, n) = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4);
  Eigen::Map<Vec>(v_out, n) = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
}

// A loop of steps in C++, without Python or the GIL: steps of dt under a held tau from
// (q, v) (offsets as in hybridnn_plant_step, held), each step's wall time [us] into times.
// Writes the final q and v into q_out, v_out.
void hybridnn_plant_run(void* handle, const double* q_in, const double* v_in,
                        const double* tau_in, double dt, const double* offsets, long steps,
                        double* times, double* q_out, double* v_out) {
  auto& P = *static_cast<Plant*>(handle);
  const int n = P.model.nv;
  Vec q = Map(q_in, n), v = Map(v_in, n);
  Vec q_next(n), v_next(n);
  for (long k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    hybridnn_plant_step(handle, q.data(), v.data(), tau_in, dt, offsets, q_next.data(),
                        v_next.data());
    const auto t1 = std::chrono::steady_clock::now();
    times[k] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    q.swap(q_next);
    v.swap(v_next);
  }
  Eigen::Map<Vec>(q_out, n) = q;
  Eigen::Map<Vec>(v_out, n) = v;
}

}  // extern "C"
