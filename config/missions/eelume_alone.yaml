# Eelume alone: its end effector (the head) goes through three poses and holds each, then
# returns; no cooperation. The paper's Eelume (robots/eelume), task stack and AGSTA gains.
name: eelume_alone
description: Eelume alone moves its end effector through three poses with reference models and holds them

simulation:
  dt: 0.001              # [s]
  duration: 150.0        # [s]
  integrator: euler
  log_every: 10          # 100 Hz

environment:
  water_density: 1025.0  # [kg/m^3]
  current: [0.0, 0.0, 0.0]

robots:
  eelume:
    path: ../../robots/eelume
    initial:
      rpy_deg: [0.0, 0.0, 0.0]
      joints_deg: [10.0, 10.0, -10.0, -10.0]
      end_effector_position: [0.0, 0.0, 0.0]
    tasks:                    # priority order, highest first
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
          position:             # NED [m]: 0.5 m ahead, then 0.3 m down and to starboard, then back
            reference_model: {natural_frequency: 0.2, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}
              - {t: 5.0, target: [0.5, 0.0, 0.0]}
              - {t: 45.0, target: [0.5, 0.3, 0.3]}
              - {t: 100.0, target: [0.0, 0.0, 0.0]}
          orientation:          # roll, pitch, yaw of the end-effector frame
            reference_model: {natural_frequency: 0.2, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}
              - {t: 45.0, rpy_deg: [0.0, 15.0, 20.0]}
              - {t: 100.0, initial: true}
      - - {type: base_attitude, axes: [pitch], gain: 0.3}
    weight: {type: joint_limits, rule: sarkar}
    controller:               # Table 1 of the paper for Eelume (config/missions/paper.yaml)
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
