// hybridnn's compiled core: the built-in plant's RK4 step on Pinocchio's C++ API.
//
// The same arithmetic as hybridnn.simulation.plant.PinocchioPlant.step's fused path (a vector
// configuration space, planes): at each of the four RK4 stages the tool's frame Jacobian
// (LOCAL_WORLD_ALIGNED) and pose, each plane's unilateral spring F_i = k_i max(n_i . (x - p_i)
// - offset, 0) (zero off a finite square), the regularised Coulomb drag
// mu_i F_i v_t / sqrt(|v_t|^2 + s^2), the joints' friction b q' + c tanh(q' / s_j), and ABA
// on tau - J^T f - tau_friction. Bound as hybridnn.core.native.PlantCore (bindings.cpp), the
// GIL released around each call. The Python functions stay the reference: tests compare them.
#include "plant.hpp"

#include <chrono>
#include <stdexcept>

namespace hybridnn {

PlantCore::PlantCore(const std::string& model, int frame, const PlantSettings& settings)
    : plant_(std::make_unique<Plant>(model, frame, settings)) {}

PlantCore::~PlantCore() = default;

long PlantCore::nq() const { return plant_->model.nq; }
long PlantCore::nv() const { return plant_->model.nv; }
const PlantSettings& PlantCore::settings() const { return plant_->s; }

std::tuple<Vec, Vec> PlantCore::step(const Vec& q, const Vec& v, const Vec& tau, double dt,
                                     const Eigen::Vector3d& offsets) {
  plant_->check(q, v, tau);
  Vec q_out(q.size()), v_out(v.size());
  plant_->step(q, v, tau, dt, offsets.data(), q_out, v_out);
  return {q_out, v_out};
}

std::tuple<Vec, Vec, Vec> PlantCore::run(const Vec& q_in, const Vec& v_in, const Vec& tau,
                                         double dt, long steps) {
  plant_->check(q_in, v_in, tau);
  Vec q = q_in, v = v_in, q_next(q.size()), v_next(v.size()), times(std::max(steps, 0L));
  const double offsets[3] = {0.0, 0.0, 0.0};
  for (long k = 0; k < steps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    plant_->step(q, v, tau, dt, offsets, q_next, v_next);
    const auto t1 = std::chrono::steady_clock::now();
    times[k] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    q.swap(q_next);
    v.swap(v_next);
  }
  return {q, v, times};
}

Contact PlantCore::contact(const Vec& q, const Vec& v, double offset) {
  plant_->check(q, v, v);
  Contact out;
  plant_->contact_record(q, v, offset, out);
  return out;
}

Vec PlantCore::acceleration(const Vec& q, const Vec& v, const Vec& tau, double offset) {
  plant_->check(q, v, tau);
  return plant_->stage(q, v, tau, offset);
}

}  // namespace hybridnn
