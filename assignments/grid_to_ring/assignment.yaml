title: Grid to ring
summary: >-
  Sixteen drones rise from their 4 x 4 ground grid into a lit horizontal ring 6 m across at
  6 m height, hold it, and land, without any pair coming close.
drones: 16
target:
  shape: ring
  spacing_m: 2.0
  params: {radius_m: 6.0, plane: horizontal, center_m: [0.0, 0.0, 6.0]}
constraints:
  d_safe_m: 1.0
  warning_distance_m: 2.0
  sigma_m: 0.1
  epsilon: 1.0e-9
  fidelity: dynamic
  time_limit_s: 60
  wall_limit_s: 60
reference:
  makespan_m: 14.7      # solution.py: 14.66 calm, 14.76 windy
scenarios:
  - {name: calm, kind: validation, seed: 1}
  - name: windy
    kind: test
    seed: 3
    disturbances: {wind_mps: [2.0, 1.0, 0.0], gust_std_mps: 0.5, sensor_noise_m: 0.03}
rubric:
  - name: safe
    weight: 35
    check: max_p_coll < epsilon
    partial: "1e-3"
    scale: log10
  - name: ring
    weight: 25
    check: target.reached
    description: all sixteen slots lit at once
  - name: held
    weight: 10
    check: target.hold_s >= 2.0
    partial: "0"
  - name: efficient
    weight: 10
    check: makespan_m <= 1.1 * reference.makespan_m
    partial: 2 * reference.makespan_m
  - name: no-collisions
    weight: 10
    check: collisions == 0
  - name: landed
    weight: 5
    check: warning_codes excludes not_landed
  - name: script-ok
    weight: 5
    check: script.outcome == "ok"
