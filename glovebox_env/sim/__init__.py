"""Simulation: the MuJoCo model and its named read-outs, contacts, grasp, rendering and spatial maths.

May import numpy, mujoco and numba (the compiled helpers), and the package's errors.
"""
