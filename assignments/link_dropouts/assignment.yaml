title: Link dropouts
summary: >-
  Eight drones form a lit ring over a radio link that loses packets. Commands the link gives
  up on must be sent again: the show has to reach the ring and land in every scenario,
  including hidden ones with heavier loss, longer latency and bursts of loss.
drones: 8
target:
  shape: ring
  spacing_m: 2.0
  params: {radius_m: 5.0, plane: horizontal, center_m: [0.0, 0.0, 5.0]}
constraints:
  fidelity: kinematic
  time_limit_s: 90
  wall_limit_s: 60
scenarios:
  - name: light-loss
    kind: validation
    seed: 1
    link: {loss_prob: 0.1, latency_s: 0.02, max_retries: 1}
  - name: heavy-loss
    kind: test
    seed: 2
    link: {loss_prob: 0.3, latency_s: 0.05, max_retries: 1}
  - name: bursts
    kind: test
    seed: 3
    link: {loss_prob: 0.2, latency_s: 0.03, max_retries: 2, loss_model: gilbert_elliott,
           burst_length_packets: 20}
rubric:
  - name: ring
    weight: 25
    check: target.reached
    description: all eight slots lit at once
  - name: slots-visited
    weight: 20
    check: target.visited >= 1.0
    partial: "0"
    description: share of the ring's slots some lit drone reached
  - name: held
    weight: 10
    check: target.hold_s >= 1.5
    partial: "0"
  - name: safe
    weight: 15
    check: max_p_coll < epsilon
  - name: landed
    weight: 15
    check: warning_codes excludes not_landed
    description: no drone left in the air, failsafe or not
  - name: script-ok
    weight: 15
    check: script.outcome == "ok"
