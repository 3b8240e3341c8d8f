title: Follow the leader
summary: >-
  A leader the grader flies crosses a field of obstacles. Write the on-board law of the four
  followers: keep the diamond behind the leader (consensus), stay clear of each other and of
  the obstacles (potential fields), and be in your final slots when the leader stops.
drones: 5
target:                       # the final slots (the leader's last waypoint + the offsets)
  file: final_slots.csv
  spacing_m: 2.9
  count: 4
constraints:
  d_safe_m: 0.6
  completion_tolerance_m: 0.5
  fidelity: kinematic
  time_limit_s: 60
  wall_limit_s: 60
leader:
  drone: 2
  path_m: [[10.0, 0.0, 4.0], [30.0, 6.0, 4.0], [50.0, -6.0, 4.0], [62.0, 0.0, 4.0]]
  speed_mps: 2.5
  depart_s: 8.0
  hold_s: 6.0
  clearance_m: 1.0
  slots_m: [[-3.0, -3.0, 0.0], [-3.0, 0.0, 0.0], [-6.0, 0.0, 0.0], [-3.0, 3.0, 0.0]]
scenarios:
  - name: field-a
    kind: validation
    seed: 1
    obstacle_field: {seed: 27, count: 10, area_m: [[14, -14], [52, 14]], radius_m: [0.4, 1.2]}
  - name: field-b
    kind: validation
    seed: 2
    link: {latency_s: 0.05, loss_prob: 0.1, max_retries: 8}
    obstacle_field: {seed: 32, count: 10, area_m: [[14, -14], [52, 14]], radius_m: [0.4, 1.2]}
  - name: hidden-sparse
    kind: test
    seed: 3
    obstacle_field: {seed: 104, count: 6, area_m: [[14, -14], [52, 14]], radius_m: [1.0, 2.0]}
  - name: hidden-dense
    kind: test
    seed: 4
    obstacle_field: {seed: 107, count: 16, area_m: [[14, -14], [52, 14]], radius_m: [0.3, 0.8],
                     min_gap_m: 1.5}
  - name: hidden-slow-link
    kind: test
    seed: 5
    link: {latency_s: 0.08, loss_prob: 0.2, max_retries: 8}
    obstacle_field: {seed: 130, count: 10, area_m: [[14, -14], [52, 14]], radius_m: [0.4, 1.2]}
rubric:
  - name: formation-mean
    weight: 25
    check: formation.mean_error_m <= 1.25
    partial: "3.0"
    description: mean distance of the followers from their slots while the leader flies, m
  - name: formation-max
    weight: 10
    check: formation.max_error_m <= 7.0
    partial: "15.0"
    description: the worst distance of any follower from its slot while the leader flies, m
  - name: no-drone-collisions
    weight: 15
    check: collisions == 0
  - name: no-obstacle-collisions
    weight: 20
    check: obstacle_collisions == 0
  - name: completed
    weight: 20
    check: formation.completed
    description: every follower within 0.5 m of its final slot while the leader holds there
  - name: landed
    weight: 5
    check: warning_codes excludes not_landed
  - name: script-ok
    weight: 5
    check: script.outcome == "ok"
