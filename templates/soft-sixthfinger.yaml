# The Soft-SixthFinger of Salvietti et al., first synergy (Sec. III).
# Lengths in mm, forces in N, stiffness in N·mm/rad, angles in rad.
fabgen: 1
name: soft-sixthfinger
module:
  flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
  link:    {length_mm: 14, height_mm: 16, width_mm: 25}
  tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3}
material:
  flexure: tpu-table1
  mapping: pchip
  infill_step_pct: 1
fingers:
  - name: sixth
    modules: 7
    routing: auto
    tendon_model: exact
    actuation: {max_force_n: 1.5, scale: fit-material}
    target:
      joint_trajectory: first-synergy.csv
