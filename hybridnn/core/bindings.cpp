// hybridnn's compiled core: its Python module (hybridnn.core.native), bound with nanobind.
//
// Every struct of settings.hpp is a Python class with its fields by name (Eigen members as
// NumPy arrays); the plant and the controller (core.hpp) are classes whose calls release the
// GIL while they compute. The module records the Pinocchio version it was compiled against
// (PINOCCHIO_VERSION): hybridnn.core refuses it at import under another one.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <stdexcept>

#include "core.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace hybridnn;

#define HYBRIDNN_FIELD(cls, name) .def_rw(#name, &cls::name)

using Release = nb::call_guard<nb::gil_scoped_release>;
using Weights = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

NB_MODULE(native, m) {
  m.doc() = "hybridnn's compiled core: the hybrid controller and the built-in plant in C++.";
  m.attr("PINOCCHIO_VERSION") = HYBRIDNN_PINOCCHIO_VERSION;
  // The force integral follows K J r / lambda (hybridnn.control.shaping.ForceIntegral).
  m.attr("TRACKING_INTEGRAL") = true;
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  nb::class_<ControllerSettings>(m, "ControllerSettings",
                                 "The hybrid controller's settings "
                                 "(hybridnn.control.settings.ControllerSettings's fields).")
      .def(nb::init<>())
      HYBRIDNN_FIELD(ControllerSettings, K)
      HYBRIDNN_FIELD(ControllerSettings, K_plus)
      HYBRIDNN_FIELD(ControllerSettings, K_minus)
      HYBRIDNN_FIELD(ControllerSettings, K_plus_rate)
      HYBRIDNN_FIELD(ControllerSettings, K_minus_rate)
      HYBRIDNN_FIELD(ControllerSettings, normals)
      HYBRIDNN_FIELD(ControllerSettings, lam)
      HYBRIDNN_FIELD(ControllerSettings, threshold)
      HYBRIDNN_FIELD(ControllerSettings, max_damping)
      HYBRIDNN_FIELD(ControllerSettings, offsets)
      HYBRIDNN_FIELD(ControllerSettings, touch_speed)
      HYBRIDNN_FIELD(ControllerSettings, braking)
      HYBRIDNN_FIELD(ControllerSettings, release)
      HYBRIDNN_FIELD(ControllerSettings, ki)
      HYBRIDNN_FIELD(ControllerSettings, band)
      HYBRIDNN_FIELD(ControllerSettings, bound)
      HYBRIDNN_FIELD(ControllerSettings, Kd)
      HYBRIDNN_FIELD(ControllerSettings, torque_limit)
      HYBRIDNN_FIELD(ControllerSettings, torque_rate_limit)
      HYBRIDNN_FIELD(ControllerSettings, period)
      HYBRIDNN_FIELD(ControllerSettings, orientation)
      HYBRIDNN_FIELD(ControllerSettings, posture_gain)
      HYBRIDNN_FIELD(ControllerSettings, rest)
      HYBRIDNN_FIELD(ControllerSettings, joint_damping)
      HYBRIDNN_FIELD(ControllerSettings, joint_coulomb)
      HYBRIDNN_FIELD(ControllerSettings, joint_slip)
      HYBRIDNN_FIELD(ControllerSettings, wrench_feedforward);

  nb::class_<NetworkSettings>(m, "NetworkSettings", "The network's gains and norm bound.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(NetworkSettings, scale_aug)
      HYBRIDNN_FIELD(NetworkSettings, gamma)
      HYBRIDNN_FIELD(NetworkSettings, fw)
      HYBRIDNN_FIELD(NetworkSettings, gv)
      HYBRIDNN_FIELD(NetworkSettings, Fw)
      HYBRIDNN_FIELD(NetworkSettings, Gv)
      HYBRIDNN_FIELD(NetworkSettings, law)
      HYBRIDNN_FIELD(NetworkSettings, kappa)
      HYBRIDNN_FIELD(NetworkSettings, max_norm);

  nb::class_<Inputs>(m, "Inputs", "One evaluation's measurement, references and state.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(Inputs, s)
      HYBRIDNN_FIELD(Inputs, s_dot)
      HYBRIDNN_FIELD(Inputs, q)
      HYBRIDNN_FIELD(Inputs, v)
      HYBRIDNN_FIELD(Inputs, force)
      HYBRIDNN_FIELD(Inputs, wrench)
      HYBRIDNN_FIELD(Inputs, fd)
      HYBRIDNN_FIELD(Inputs, fd_rate)
      HYBRIDNN_FIELD(Inputs, fd_accel)
      HYBRIDNN_FIELD(Inputs, xd)
      HYBRIDNN_FIELD(Inputs, xd_rate)
      HYBRIDNN_FIELD(Inputs, xd_accel)
      HYBRIDNN_FIELD(Inputs, Rd)
      HYBRIDNN_FIELD(Inputs, omega_d)
      HYBRIDNN_FIELD(Inputs, alpha_d)
      HYBRIDNN_FIELD(Inputs, qd_dot)
      HYBRIDNN_FIELD(Inputs, qd_ddot)
      HYBRIDNN_FIELD(Inputs, armed)
      HYBRIDNN_FIELD(Inputs, integral)
      HYBRIDNN_FIELD(Inputs, last);

  nb::class_<Evaluation>(m, "Evaluation", "One evaluation's numbers (HybridOutput's); each call's own arrays.")
      .def_rw("qr_dot", &Evaluation::qr_dot)
      .def_rw("qr_ddot", &Evaluation::qr_ddot)
      .def_rw("r", &Evaluation::r)
      .def_rw("tau", &Evaluation::tau)
      .def_rw("h_hat", &Evaluation::h_hat)
      .def_rw("state_rate", &Evaluation::state_rate)
      .def_rw("x", &Evaluation::x)
      .def_rw("condition", &Evaluation::condition)
      .def_rw("damping", &Evaluation::damping)
      .def_rw("nullspace_error", &Evaluation::nullspace_error)
      .def_rw("saturated", &Evaluation::saturated);

  nb::class_<PlantSettings>(m, "PlantSettings", "The built-in plant's planes and friction.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(PlantSettings, points)
      HYBRIDNN_FIELD(PlantSettings, normals)
      HYBRIDNN_FIELD(PlantSettings, stiffness)
      HYBRIDNN_FIELD(PlantSettings, mu)
      HYBRIDNN_FIELD(PlantSettings, half)
      HYBRIDNN_FIELD(PlantSettings, slip)
      HYBRIDNN_FIELD(PlantSettings, joint_damping)
      HYBRIDNN_FIELD(PlantSettings, joint_coulomb)
      HYBRIDNN_FIELD(PlantSettings, joint_slip);

  nb::class_<Contact>(m, "Contact", "The plant's contact: forces, the tool's wrench, position.")
      .def_ro("force", &Contact::force)
      .def_ro("wrench", &Contact::wrench)
      .def_ro("position", &Contact::position);

  nb::class_<LoopLimits>(m, "LoopLimits", "A run's safety limits.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(LoopLimits, max_torque)
      HYBRIDNN_FIELD(LoopLimits, max_velocity)
      HYBRIDNN_FIELD(LoopLimits, max_weight_norm)
      HYBRIDNN_FIELD(LoopLimits, effort)
      HYBRIDNN_FIELD(LoopLimits, max_force);

  nb::class_<References>(m, "References", "A run's references, one row per period.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(References, t)
      HYBRIDNN_FIELD(References, s)
      HYBRIDNN_FIELD(References, s_dot)
      HYBRIDNN_FIELD(References, fd)
      HYBRIDNN_FIELD(References, fd_rate)
      HYBRIDNN_FIELD(References, fd_accel)
      HYBRIDNN_FIELD(References, xd)
      HYBRIDNN_FIELD(References, xd_rate)
      HYBRIDNN_FIELD(References, xd_accel);

  nb::class_<LoopState>(m, "LoopState", "The controller's state between periods.")
      .def(nb::init<>())
      HYBRIDNN_FIELD(LoopState, armed)
      HYBRIDNN_FIELD(LoopState, integral)
      HYBRIDNN_FIELD(LoopState, engaged)
      HYBRIDNN_FIELD(LoopState, last)
      HYBRIDNN_FIELD(LoopState, has_last);

  nb::class_<LoopLog>(m, "LoopLog", "A closed loop's record, one row per period made.")
      .def_ro("made", &LoopLog::made)
      .def_ro("q", &LoopLog::q)
      .def_ro("v", &LoopLog::v)
      .def_ro("x", &LoopLog::x)
      .def_ro("position", &LoopLog::position)
      .def_ro("force", &LoopLog::force)
      .def_ro("tau", &LoopLog::tau)
      .def_ro("r", &LoopLog::r)
      .def_ro("saturated", &LoopLog::saturated)
      .def_ro("condition", &LoopLog::condition)
      .def_ro("damping", &LoopLog::damping)
      .def_ro("nullspace_error", &LoopLog::nullspace_error)
      .def_ro("weight_norm_W", &LoopLog::weight_norm_W)
      .def_ro("weight_norm_V", &LoopLog::weight_norm_V)
      .def_ro("step_us", &LoopLog::step_us)
      .def_ro("times", &LoopLog::times);

  nb::class_<PlantCore>(m, "PlantCore", "The built-in plant's compiled RK4 step.")
      .def(nb::init<const std::string&, int, const PlantSettings&>(), "model"_a, "frame"_a,
           "settings"_a, Release())
      .def_prop_ro("nq", &PlantCore::nq)
      .def_prop_ro("nv", &PlantCore::nv)
      .def_prop_ro("settings", &PlantCore::settings, nb::rv_policy::copy)
      .def("step", &PlantCore::step, "q"_a, "v"_a, "tau"_a, "dt"_a, "offsets"_a, Release())
      .def("run", &PlantCore::run, "q"_a, "v"_a, "tau"_a, "dt"_a, "steps"_a, Release())
      .def("contact", &PlantCore::contact, "q"_a, "v"_a, "offset"_a, Release())
      .def("acceleration", &PlantCore::acceleration, "q"_a, "v"_a, "tau"_a, "offset"_a,
           Release());

  nb::class_<ControllerCore>(m, "ControllerCore", "The hybrid controller's compiled evaluation.")
      .def(nb::init<const std::string&, const std::string&, int, int, int,
                    const ControllerSettings&, double>(),
           "model"_a, "dynamics"_a, "frame"_a, "rows"_a, "position_rows"_a, "settings"_a,
           "free_gap"_a, Release())
      .def_prop_ro("nq", &ControllerCore::nq)
      .def_prop_ro("nv", &ControllerCore::nv)
      .def_prop_ro("rows", &ControllerCore::rows)
      .def_prop_ro("position_rows", &ControllerCore::position_rows)
      .def_prop_ro("planes", &ControllerCore::planes)
      .def_prop_ro("free_gap", &ControllerCore::free_gap)
      .def_prop_ro("weights", &ControllerCore::weights)
      .def_prop_ro("settings", &ControllerCore::settings, nb::rv_policy::copy)
      .def_prop_ro("network", &ControllerCore::network, nb::rv_policy::copy)
      .def("configure", &ControllerCore::configure, "settings"_a)
      .def("move_gains", &ControllerCore::move_gains, "K"_a, "K_plus"_a, "K_minus"_a,
           "normals"_a)
      .def(
          "bind_network",
          [](ControllerCore& c, Weights theta, long inputs, long hidden,
             const NetworkSettings& settings) {
            c.bind_network(theta.data(), inputs, hidden, settings);
          },
          "theta"_a, "inputs"_a, "hidden"_a, "settings"_a,
          "Read (and, in the loops, step) these weights in place; the caller keeps them alive.")
      .def("unbind_network",
           [](ControllerCore& c) { c.bind_network(nullptr, 0, 0, NetworkSettings()); })
      .def("evaluate", &ControllerCore::evaluate, "inputs"_a, Release())
      .def("time", &ControllerCore::time, "count"_a, "floor"_a = false, Release())
      .def("continuous_step", &ControllerCore::continuous_step, "plant"_a, "q"_a, "v"_a, "h"_a,
           "references"_a, "offsets"_a, "armed"_a, "integral"_a, "measured_wrench"_a, Release())
      .def(
          "run",
          [](ControllerCore& c, PlantCore& plant, const Vec& q, const Vec& v, long substeps,
             const References& refs, LoopState& state, const LoopLimits& limits) {
            Vec qa = q, va = v;
            LoopLog log = c.run(plant, qa, va, substeps, refs, state, limits);
            return std::make_tuple(std::move(log), std::move(qa), std::move(va));
          },
          "plant"_a, "q"_a, "v"_a, "substeps"_a, "references"_a, "state"_a, "limits"_a,
          Release());
}
