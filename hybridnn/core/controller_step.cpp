// hybridnn's compiled core: the hybrid controller's evaluation (Eq. 2, 24-28, 38) in one call.
//
// ControllerCore (core.hpp) around the hybrid controller (hybrid_controller.hpp) and the loops
// around it (closed_loops.hpp), one translation unit: its settings, its evaluation, its timing,
// the continuous-time RK4 step and the sampled closed loop.
#include <chrono>

#include "closed_loops.hpp"

namespace hybridnn {

ControllerCore::ControllerCore(const std::string& model, const std::string& dynamics, int frame,
                               int rows, int position_rows, const ControllerSettings& settings,
                               double free_gap)
    : ctrl_(std::make_unique<Controller>(model, frame, rows, position_rows)) {
  if (!dynamics.empty()) ctrl_->dynamics = std::make_unique<DynamicsModel>(dynamics);
  ctrl_->free_gap = free_gap;
  ctrl_->configure(settings);
}

ControllerCore::~ControllerCore() = default;

long ControllerCore::nq() const { return ctrl_->model.nq; }
long ControllerCore::nv() const { return ctrl_->model.nv; }
long ControllerCore::rows() const { return ctrl_->m; }
long ControllerCore::position_rows() const { return ctrl_->nx; }
long ControllerCore::planes() const { return ctrl_->p; }
double ControllerCore::free_gap() const { return ctrl_->free_gap; }
const ControllerSettings& ControllerCore::settings() const { return ctrl_->s; }
void ControllerCore::configure(const ControllerSettings& settings) { ctrl_->configure(settings); }
const NetworkSettings& ControllerCore::network() const { return ctrl_->net; }
long ControllerCore::weights() const { return ctrl_->weights(); }

void ControllerCore::move_gains(const Mat& K, const Mat& K_plus, const Mat& K_minus,
                                const Mat& normals) {
  ControllerSettings& s = ctrl_->s;
  check_shape(K, s.K.rows(), s.K.cols(), "K", false);
  check_shape(K_plus, s.K_plus.rows(), s.K_plus.cols(), "K_plus", false);
  check_shape(K_minus, s.K_minus.rows(), s.K_minus.cols(), "K_minus", false);
  check_shape(normals, s.normals.rows(), s.normals.cols(), "normals", false);
  s.K = K, s.K_plus = K_plus, s.K_minus = K_minus, s.normals = normals;
}

void ControllerCore::bind_network(double* theta, long inputs, long hidden,
                                  const NetworkSettings& settings) {
  Controller& c = *ctrl_;
  c.theta = theta;
  c.n_in = theta ? inputs : 0;
  c.hidden = theta ? hidden : 0;
  c.net = settings;
  if (theta && inputs != 2 * c.model.nv + c.model.nq + c.p)
    throw std::invalid_argument("the network's inputs: [r, F, q, q'] (2 nv + nq + p)");
}

Evaluation ControllerCore::evaluate(const Inputs& in) {
  ctrl_->check(in);
  Evaluation out;
  ctrl_->evaluate(in, out);
  ctrl_->last_inputs = in;
  return out;
}

Vec ControllerCore::time(long count, bool floor) {
  Controller& C = *ctrl_;
  const Inputs& in = C.last_inputs;
  if (in.q.size() != C.model.nq) throw std::invalid_argument("time: no evaluation yet");
  Vec times(std::max(count, 0L));
  Evaluation out;
  for (long k = 0; k < count; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!floor) {
      C.evaluate(in, out);
    } else {
      pinocchio::computeJointJacobiansTimeVariation(C.model, C.data, in.q, in.v);
      pinocchio::updateFramePlacement(C.model, C.data, C.frame);
      pinocchio::getFrameJacobian(C.model, C.data, C.frame, pinocchio::LOCAL_WORLD_ALIGNED, C.J6);
      pinocchio::getFrameJacobianTimeVariation(C.model, C.data, C.frame,
                                               pinocchio::LOCAL_WORLD_ALIGNED, C.Jdot6);
      if (C.dynamics) C.dynamics->h(in.q, in.v, in.v, in.v);
    }
    times[k] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                   .count();
  }
  return times;
}

// A run's references: one row per period, the sizes the controller takes.
static void check_references(const Controller& c, const References& r) {
  const Eigen::Index n = r.rows(), p = c.p, nx = c.nx;
  const auto fits = [n](const RowMat& a, Eigen::Index cols) {
    return a.rows() == n && a.cols() == cols;
  };
  if (r.s.size() != n || r.s_dot.size() != n || !fits(r.fd, p) || !fits(r.fd_rate, p) ||
      !fits(r.fd_accel, p) || !fits(r.xd, nx) || !fits(r.xd_rate, nx) || !fits(r.xd_accel, nx))
    throw std::invalid_argument("the references: t, s, s_dot (N), fd and rates (N, p), xd and "
                                "rates (N, nx)");
}

static void check_state(const Controller& c, const LoopState& s) {
  if (s.armed.size() != c.p || s.integral.size() != c.p || s.engaged.size() != c.p ||
      s.last.size() != c.model.nv)
    throw std::invalid_argument("the loop's state: armed, integral, engaged (p), last (nv)");
}

std::tuple<Evaluation, Vec, Vec> ControllerCore::continuous_step(
    PlantCore& plant, const Vec& q, const Vec& v, double h, const References& refs,
    const Eigen::Vector3d& offsets, const Vec& armed, const Vec& integral, bool measured_wrench) {
  Controller& C = *ctrl_;
  check_references(C, refs);
  if (refs.rows() != 3) throw std::invalid_argument("continuous_step: three reference rows");
  plant.impl().check(q, v, v);
  LoopState state;
  state.armed = armed.size() ? armed : Vec(Vec::Zero(C.p));
  state.integral = integral.size() ? integral : Vec(Vec::Zero(C.p));
  Vec qa = q, va = v;
  Evaluation first;
  C.continuous(plant.impl(), qa, va, h, refs, offsets.data(), state, measured_wrench, first);
  return {first, qa, va};
}

LoopLog ControllerCore::run(PlantCore& plant, Vec& q, Vec& v, long substeps,
                            const References& refs, LoopState& state, const LoopLimits& limits) {
  Controller& C = *ctrl_;
  check_references(C, refs);
  check_state(C, state);
  plant.impl().check(q, v, v);
  if (plant.impl().p != C.p) throw std::invalid_argument("the plant's planes differ from p");
  const Eigen::Index n = refs.rows(), nv = C.model.nv;
  // Written here first, so that the loop meets no page fault: a fresh array's pages are mapped
  // on first write, a 2 MB huge page zeroed at once (5-7 ms stalls, one every 2 MB of log,
  // measured on the development machine).
  LoopLog log;
  log.q.setZero(n, C.model.nq), log.v.setZero(n, nv), log.x.setZero(n, C.nx);
  log.position.setZero(n, 3), log.force.setZero(n, C.p), log.tau.setZero(n, nv);
  log.r.setZero(n, nv);
  for (Vec* column : {&log.saturated, &log.condition, &log.damping, &log.nullspace_error,
                      &log.weight_norm_W, &log.weight_norm_V, &log.step_us, &log.times})
    column->setZero(n);
  log.made = C.run(plant.impl(), q, v, substeps, refs, state, limits, log);
  return log;
}

}  // namespace hybridnn
