"""The model layer: arms (Pinocchio), the reference arms, surfaces, inverse kinematics."""
