# Cooperative transport (issue "Cooperative transport"): Phoenix and Eelume hold a 2-m pipe
# rigidly (closed chain, docs/transport.md), carry it 3 m north and 1 m east and turn it 30 deg in
# yaw. The controllers are the paper's (task priority eq. 10-25, AGSTA eq. 26-34); the operation
# point is the object frame (cooperation type object_transport).
name: transport
description: Phoenix and Eelume carry a 2-m pipe 3.2 m and turn it 30 deg (closed-chain dynamics)

simulation:
  dt: 0.001              # [s]
  duration: 60.0         # [s]
  integrator: euler      # the closed chain runs with the Euler step
  log_every: 10
  transient: 10.0        # [s] the figures of merit are taken after it

environment:
  water_density: 1025.0
  current: [0.0, 0.0, 0.0]

object:
  path: ../../objects/pipe
  initial: {position: [0.0, 0.0, 5.0], rpy_deg: [0.0, 0.0, 0.0]}   # pipe level, along north
  grasps: {phoenix: grasp_phoenix, eelume: grasp_eelume}          # robot: the pipe's link it holds

cooperation:
  type: object_transport
  robots: [phoenix, eelume]
  gain_P: 0.5                 # [1/s] on the object's position error
  gain_O: 0.5                 # [1/s] on its attitude error
  internal_force: {target: 0.0, gain: 1.0e-6, moment_gain: 1.0e-4}
  position:
    reference_model: {natural_frequency: 0.2, damping: 1.0}
    schedule:
      - {t: 0.0, initial: true}
      - {t: 5.0, target: [3.0, 1.0, 5.0]}
  orientation:
    reference_model: {natural_frequency: 0.2, damping: 1.0}
    schedule:
      - {t: 0.0, initial: true}
      - {t: 5.0, rpy_deg: [0.0, 0.0, 30.0]}

x-agsta-phoenix: &agsta_phoenix   # the paper's (config/missions/paper.yaml)
  type: agsta
  beta: 80.0
  lambda: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 10.0, 10.0, 10.0]
  gamma1: 1.0
  omega1: 2.0
  gamma2: [4.0e-7, 4.0e-7, 4.0e-7, 8.0e-9, 8.0e-9, 8.0e-9, 4.0e-10, 4.0e-10, 4.0e-10]
  omega2: 2.0
  alpha_m: [5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-6, 5.0e-6, 5.0e-6]
  k1_initial: [500, 500, 500, 500, 500, 500, 10, 10, 10]
  K_p: 1.0
  K_o: 1.0
  K_theta: 1.0

robots:
  phoenix:
    path: ../../robots/phoenix
    # base pose from the grasp (level, heading east); arm bent as in the paper mission
    initial: {joints_deg: [30.0, -60.0, 30.0]}
    tasks:
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # unused: the scheme gives the whole command (gain_P, gain_O)
      - - {type: base_attitude, axes: [roll, pitch], gain: 3.0}
    weight: {type: joint_limits, rule: sarkar}
    controller:
      <<: *agsta_phoenix

  eelume:
    path: ../../robots/eelume
    # base pose from the grasp (heading west, head on the pipe's north end)
    initial: {joints_deg: [10.0, 10.0, -10.0, -10.0]}
    tasks:
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
      - - {type: base_attitude, axes: [pitch], gain: 0.3}
    weight: {type: joint_limits, rule: sarkar}
    controller:
      type: agsta
      beta: 80.0
      lambda: [0.01, 0.01, 0.01, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0, 10.0]
      gamma1: 1.0
      omega1: 2.0
      gamma2: [4.0e-10, 4.0e-10, 4.0e-10, 8.0e-9, 8.0e-9, 8.0e-9, 4.0e-10, 4.0e-10, 4.0e-10, 4.0e-10]
      omega2: 2.0
      alpha_m: [5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-6, 5.0e-6, 5.0e-6, 5.0e-6]
      k1_initial: 1.0
      K_p: 1.0
      K_o: 1.0
      K_theta: 1.0
