"""Mechanics of the tendon-driven modular finger (pure numpy, no meshes).

- :mod:`.tendon`: tendon length change and Jacobian of one joint, eqs. (10)-(12).
- :mod:`.stiffness`: joint stiffness from a sampled trajectory, eq. (9), Remarks 2-3.
- :mod:`.statics`: forward statics ``k_i q_i = f J_i(q_i)`` and planar kinematics.
- :mod:`.scale`: absolute scale from force or material range, Remark 1.
"""
