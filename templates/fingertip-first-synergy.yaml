# Design from a fingertip path: the path the paper's first-synergy finger traces.
fabgen: 1
name: fingertip-first-synergy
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
    design_method: fit          # fit (default) | paper: inverse kinematics + eq. (9) mean
    match: points               # points: at the target's forces | path: shape only
    actuation: {scale: fit-material}
    target:
      fingertip_trajectory: first-synergy-fingertip.csv   # rows f_n, x_mm, y_mm (optionally phi_rad)
