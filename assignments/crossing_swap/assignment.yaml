title: Crossing swap
summary: >-
  Eight drones in a row slide up into an offset row. Pair drones with slots so no two paths
  come close: the greedy pairing in the starter sends one drone across the whole row.
drones: 8
start:
  shape: line
  spacing_m: 2.4
  params: {length_m: 17.5, plane: vertical, center_m: [0.0, 0.0, 4.0]}
target:
  shape: line
  spacing_m: 2.4
  params: {length_m: 17.5, plane: vertical, center_m: [1.5, 0.0, 7.0]}
constraints:
  d_safe_m: 1.0
  epsilon: 1.0e-9
  fidelity: kinematic
  time_limit_s: 60
  wall_limit_s: 60
reference:
  makespan_m: 19.4      # solution.py's makespan (min-sum-squares, arrivals together)
scenarios:
  - {name: calm, kind: validation, seed: 1}
  - name: slow-link
    kind: test
    seed: 2
    link: {latency_s: 0.05, loss_prob: 0.02}
rubric:
  - name: safe
    weight: 40
    check: max_p_coll < epsilon
    partial: "1e-3"
    scale: log10
    description: every pair stays far enough apart (seed model P_coll below epsilon)
  - name: no-collisions
    weight: 15
    check: collisions == 0
  - name: row-a
    weight: 10
    check: start.reached
    description: all eight drones lit in row A at once
  - name: row-b
    weight: 15
    check: target.after_start
    description: then all eight lit in row B at once
  - name: efficient
    weight: 10
    check: makespan_m <= 1.1 * reference.makespan_m
    partial: 2 * reference.makespan_m
  - name: landed
    weight: 5
    check: warning_codes excludes not_landed
  - name: script-ok
    weight: 5
    check: script.outcome == "ok"
