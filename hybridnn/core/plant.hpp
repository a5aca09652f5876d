// hybridnn's compiled core: the built-in plant (its model, planes and friction) on Pinocchio.
//
// The arithmetic of plant_step.cpp (PlantCore) and of the controller's loops (closed_loops.hpp).
#pragma once

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include "pinocchio_headers.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "core.hpp"

namespace hybridnn {

struct Plant {
  pinocchio::Model model;
  pinocchio::Data data;
  pinocchio::FrameIndex frame;
  PlantSettings s;
  int p;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6;

  Plant(const std::string& serialized, int frame_id, const PlantSettings& settings) : s(settings) {
    model.loadFromString(serialized);
    data = pinocchio::Data(model);
    if (frame_id < 0 || static_cast<std::size_t>(frame_id) >= model.frames.size())
      throw std::invalid_argument("the tool frame is not in the plant's model");
    frame = static_cast<pinocchio::FrameIndex>(frame_id);
    J6.setZero(6, model.nv);
    p = static_cast<int>(s.normals.rows());
    const Eigen::Index nv = model.nv;
    if (s.points.rows() != p || s.points.cols() != 3 || s.normals.cols() != 3 ||
        s.stiffness.size() != p || s.mu.size() != p)
      throw std::invalid_argument("the plant's planes: points, normals (p, 3), stiffness, mu (p)");
    if ((s.joint_damping.size() != 0 && s.joint_damping.size() != nv) ||
        (s.joint_coulomb.size() != 0 && s.joint_coulomb.size() != nv))
      throw std::invalid_argument("the plant's joint friction: one value per joint, or none");
  }

  void check(const Vec& q, const Vec& v, const Vec& tau) const {
    if (q.size() != model.nq || v.size() != model.nv || tau.size() != model.nv)
      throw std::invalid_argument("q, v, tau: the plant's nq, nv, nv entries");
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
      const Eigen::Vector3d n = s.normals.row(i).transpose();
      const Eigen::Vector3d d = x - s.points.row(i).transpose();
      const double along_n = n.dot(d);
      double depth = along_n - offset;
      if (s.half >= 0.0 && (d - along_n * n).cwiseAbs().maxCoeff() > s.half) depth = 0.0;
      const double F = s.stiffness[i] * std::max(depth, 0.0);
      if (forces != nullptr) forces[i] = F;
      f += F * n;
      if (s.mu[i] != 0.0 && F > 0.0) {
        const Eigen::Vector3d slide = xdot - n.dot(xdot) * n;
        f += (s.mu[i] * F / std::sqrt(slide.dot(slide) + s.slip * s.slip)) * slide;
      }
    }
    return f;
  }

  // The contact's record: each plane's force, the wrench on the tool (its force with the drag,
  // a zero torque) and the tool's position.
  void contact_record(const Vec& q, const Vec& v, double offset, Contact& out) {
    out.force.resize(p);
    const Eigen::Vector3d f = contact(q, v, offset, out.force.data());
    out.wrench << f, Eigen::Vector3d::Zero();
    out.position = data.oMf[frame].translation();
  }

  // q'' at (q, v) under tau with the surface displaced by offset (one RK4 stage).
  Vec stage(const Vec& q, const Vec& v, const Vec& tau, double offset) {
    const Eigen::Vector3d f = contact(q, v, offset, nullptr);
    const auto J = J6.topRows<3>();
    Vec friction = Vec::Zero(model.nv);
    if (s.joint_damping.size() > 0) friction += s.joint_damping.cwiseProduct(v);
    if (s.joint_coulomb.size() > 0)
      for (int j = 0; j < model.nv; ++j)
        friction[j] += s.joint_coulomb[j] * std::tanh(v[j] / s.joint_slip);
    const Vec drive = tau - (J.transpose() * f + friction);
    pinocchio::aba(model, data, q, v, drive);
    return data.ddq;
  }

  // One classical RK4 step of dt under a held tau; offsets at t, t + dt / 2, t + dt.
  void step(const Vec& q, const Vec& v, const Vec& tau, double dt, const double* offsets,
            Vec& q_out, Vec& v_out) {
    const double half = 0.5 * dt;
    const Vec a1 = stage(q, v, tau, offsets[0]);
    const Vec v2 = v + half * a1;
    const Vec a2 = stage(q + half * v, v2, tau, offsets[1]);
    const Vec v3 = v + half * a2;
    const Vec a3 = stage(q + half * v2, v3, tau, offsets[1]);
    const Vec v4 = v + dt * a3;
    const Vec a4 = stage(q + dt * v3, v4, tau, offsets[2]);
    q_out = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4);
    v_out = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
  }
};

}  // namespace hybridnn
