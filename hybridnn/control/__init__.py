"""The control layer: the controller interface, the hybrid controller, its parts, baselines.

Depends on :mod:`hybridnn.model` only.
"""
