# The paper's claim of robustness, tested: the paper mission (config/missions/paper.yaml) under
# random ocean currents, plant-model mismatch and measurement noise, 100 runs.
#   uvms campaign config/campaigns/paper_robustness.yaml
# docs/robustness.md discusses the result.
name: paper_robustness
description: The paper mission under random currents, added-mass and damping mismatch, and measurement noise

mission: ../missions/paper.yaml

overrides:
  # a current drawn per run (its mean below), varying around that mean as a first-order
  # Gauss-Markov process (Fossen 2021, sec. 8.1) with a minute's correlation time, band-limited
  # to changes over a second (sample_time; docs/robustness.md)
  environment.current: {std: [0.05, 0.05, 0.01], time_constant: 60.0, sample_time: 1.0}

random:
  environment.current.speed: {uniform: [0.0, 0.5]}          # [m/s] horizontal mean
  environment.current.direction_deg: {uniform: [0.0, 360.0]}
  # the simulated plants differ from the descriptions the controllers were tuned on, +-20 %
  robots.phoenix.plant.added_mass: {uniform: [0.8, 1.2]}
  robots.phoenix.plant.damping: {uniform: [0.8, 1.2]}
  robots.eelume.plant.added_mass: {uniform: [0.8, 1.2]}
  robots.eelume.plant.damping: {uniform: [0.8, 1.2]}
  # white noise at 1 kHz on the state each controller sees, or none: navigation-grade figures
  # (position 1 mm, attitude 0.01 deg, joint encoders 1e-4 rad; velocities 1 mm/s, 1e-4 rad/s,
  # 1e-3 rad/s); half the runs of each robot with, half without (drawn)
  robots.phoenix.measurement_noise: &noise
    choice:
      - {position: 0.0, attitude_deg: 0.0, joints: 0.0, linear_velocity: 0.0, angular_velocity: 0.0,
         joint_velocity: 0.0}
      - {position: 1.0e-3, attitude_deg: 0.01, joints: 1.0e-4, linear_velocity: 1.0e-3,
         angular_velocity: 1.0e-4, joint_velocity: 1.0e-3}
  robots.eelume.measurement_noise: *noise
samples: 100
seed: 2022

criteria:
  # the paper's claim (section 6.4): end-effector errors below 6 mm after the transient
  phoenix.ee_position_error.max: {max: 0.006}
  eelume.ee_position_error.max: {max: 0.006}
  # what a control engineer flags: actuators saturated in more than 5 % of the samples
  phoenix.saturated_fraction: {max: 0.05}
  eelume.saturated_fraction: {max: 0.05}
