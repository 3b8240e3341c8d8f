title: A lit shape
summary: >-
  One drone traces a lit diamond in the sky: take off, pass every point of the outline with
  its light on, and land.
drones: 1
target:
  shape: polygon
  count: 8
  spacing_m: 2.0
  params: {sides: 4, radius_m: 4.0, plane: vertical, center_m: [0.0, 0.0, 6.0]}
constraints:
  completion_tolerance_m: 0.3
  max_speed_horizontal_mps: 4.0
  fidelity: dynamic
  time_limit_s: 60
  wall_limit_s: 30
scenarios:
  - {name: calm, kind: validation, seed: 1}
  - name: gusty
    kind: test
    seed: 7
    disturbances: {wind_mps: [1.0, 0.0, 0.0], gust_std_mps: 0.3}
rubric:
  - name: traced
    weight: 60
    check: target.visited >= 1.0
    partial: "0"
    description: share of the diamond's eight points the lit drone passed within 0.3 m of
  - name: within-limits
    weight: 10
    check: speed_within_limits
  - name: no-crash
    weight: 10
    check: not crashed
  - name: landed
    weight: 10
    check: warning_codes excludes not_landed
  - name: script-ok
    weight: 10
    check: script.outcome == "ok"
