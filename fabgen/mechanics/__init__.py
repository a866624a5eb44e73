"""Mechanics of the tendon-driven modular finger (numpy; SciPy's least squares for the fit).

- :mod:`.tendon`: tendon length change and Jacobian of one joint, eqs. (10)-(12).
- :mod:`.chain`: the finger's planar chain, one frozen record: poses, fingertip, its Jacobian.
- :mod:`.statics`: forward statics ``k_i q_i = f J_i(q_i)``.
- :mod:`.stiffness`: joint stiffness from a sampled trajectory, eq. (9), Remarks 2-3.
- :mod:`.scale`: absolute scale from force or material range, Remark 1.
- :mod:`.ik`: inverse kinematics of the chain (Sec. II-A).
- :mod:`.paper`: the paper's design from a fingertip trajectory (IK, then eq. 9).
- :mod:`.path`: fingertip targets, their residuals (points or path) and tracking errors.
- :mod:`.lsq`: bounded nonlinear least squares (SciPy's trf, imported lazily).
- :mod:`.fitmodel`: the fit's forward model in signed compliance and gauge parameters.
- :mod:`.fit`: the constant-stiffness fit of a fingertip trajectory, step by step.
"""
