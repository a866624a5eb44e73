# A second-synergy-like finger: its proximal joint bends backwards, so eq. (9)
# gives it a negative stiffness and it gets switched routing (Remark 3).
fabgen: 1
name: second-synergy
module:
  flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
  link:    {length_mm: 14, height_mm: 16, width_mm: 25}
  tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3}
material:
  flexure: tpu-table1
  mapping: proportional
  infill_step_pct: 1
fingers:
  - name: sixth
    modules: 7
    routing: auto
    tendon_model: exact
    actuation: {max_force_n: 2.0, scale: fit-material}
    target:
      joint_trajectory: second-synergy.csv
