"""Simulation: the MuJoCo model and its named read-outs, contacts, grasp, rendering and spatial maths.

May import numpy and mujoco only.
"""
