# Design from a fingertip path: a curl that tightens as it closes (a logarithmic
# spiral from the straight finger's tip). No constant stiffness follows it exactly;
# the fit finds the best compromise and says how far off it is.
fabgen: 1
name: fingertip-curl
module:
  flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
  link:    {length_mm: 14, height_mm: 16, width_mm: 25}
  tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3}
material:
  flexure: tpu-table1
  mapping: pchip
  infill_step_pct: 1
fingers:
  - name: curl
    modules: 7
    routing: auto
    tendon_model: exact
    design_method: fit          # fit (default) | paper: inverse kinematics + eq. (9) mean
    match: points               # points: at the target's forces | path: shape only
    actuation: {scale: fit-material}
    target:
      fingertip_trajectory: curl-fingertip.csv   # rows f_n, x_mm, y_mm (optionally phi_rad)
