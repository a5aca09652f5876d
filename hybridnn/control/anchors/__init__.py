"""The anchors: the force controllers people use, ported from their own sources.

Each module holds one law, written from its source's code and defaults (the source's
repository and file are named in its docstring): ros2_controllers' admittance controller
([`admittance`][hybridnn.control.anchors.admittance]), the FZI cartesian force and
compliance controllers ([`fzi_force`][hybridnn.control.anchors.fzi_force],
[`fzi_compliance`][hybridnn.control.anchors.fzi_compliance], on the forward-dynamics
solver of [`forward_dynamics`][hybridnn.control.anchors.forward_dynamics]), libfranka's
force-control example ([`franka_force`][hybridnn.control.anchors.franka_force]) and Isaac
Lab's operational-space controller ([`osc`][hybridnn.control.anchors.osc]). The laws that
command joint positions reach the torque interface through the joint loop of
[`joint_loop`][hybridnn.control.anchors.joint_loop]; what they share is in
[`base`][hybridnn.control.anchors.base].
"""
