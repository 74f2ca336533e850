"""prosthesis_env: Gymnasium environments for variable-impedance control of an above-knee prosthesis.

Importing this package is light (numpy, numba, gymnasium, yaml): torch, stable-baselines3 and
pybullet are only imported by the parts that need them (optional extras ``train``, ``pybullet``).
"""

__version__ = "0.1.0"
