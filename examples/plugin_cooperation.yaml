# A cooperation-scheme plugin (examples/plugins/leader_follower.py): Phoenix leads its end
# effector 0.3 m north; Eelume's end effector keeps its initial offset from Phoenix's. The robots,
# tasks and controllers are those of the paper mission (config/missions/paper.yaml).
# See docs/extending.md.
name: plugin_cooperation
plugins: [plugins/leader_follower.py]
simulation: {dt: 0.001, duration: 40.0, integrator: euler, log_every: 10}
environment: {water_density: 1025.0, current: [0.0, 0.0, 0.0]}
cooperation:
  type: leader_follower     # the plugin's type
  robots: [phoenix, eelume]
  target: [1.157107, 0.15, 0.857107]    # Phoenix's initial end-effector position + 0.3 m north
  offset: [-1.714214, -0.3, -1.714214]  # Eelume's initial end effector relative to Phoenix's
  gain: 0.2
# The same AGSTA structure and Table 1 gains for both robots; K_p, K_o, K_theta (eq. 31) are not
# given in the paper: K_o = 1 is the paper's (33b); K_p = K_theta = 1 are our choice.
x-agsta-phoenix: &agsta_phoenix   # keys starting with "x-" are YAML anchors, ignored by uvms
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
    path: ../robots/phoenix
    # Heading east (yaw 90 deg) so the hull lies away from the virtual line; arm bent
    # (30, -60, 30) deg so the end effector is level with the base and away from the straight-arm
    # singularity. The end effector starts at P(0) + L(0)/2 with L(0) = L_d(0) + (0.3, 0.3, 0.3) m
    # = (1.7142, 0.3, 1.7142) m: 0.3 m off the reference in x, y and z (section 6.4).
    initial:
      rpy_deg: [0.0, 0.0, 90.0]
      joints_deg: [30.0, -60.0, 30.0]
      end_effector_position: [0.857107, 0.15, 0.857107]
    tasks:                    # priority order, highest first (section 4.3)
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
          # the position reference comes from the cooperation scheme; the attitude set-points
          # (roll, pitch, yaw of the end-effector frame) go through a reference model. Phoenix's
          # arm has y-joints only: its end-effector roll is its base roll (section 6.4).
          orientation:
            reference_model: {natural_frequency: 0.2, damping: 1.0}
            schedule:
              - {t: 0.0, rpy_deg: [0.0, 0.0, 90.0]}
              - {t: 60.0, rpy_deg: [5.0, -20.0, 100.0]}
      - - {type: base_attitude, axes: [roll, pitch], gain: 3.0}   # level: target 0 (eq. 19-24)
    weight: {type: joint_limits, rule: sarkar}
    controller:
      <<: *agsta_phoenix

  eelume:
    path: ../robots/eelume
    # Tail (base) to the west, head pointing east at Phoenix's end effector; joints slightly bent
    # away from the straight (kinematically singular for roll-about-axis) chain.
    # End effector at P(0) - L(0)/2 = (-0.857107, -0.15, -0.857107) m.
    initial:
      rpy_deg: [0.0, 0.0, 0.0]
      joints_deg: [10.0, 10.0, -10.0, -10.0]
      end_effector_position: [-0.857107, -0.15, -0.857107]
    tasks:
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
          orientation:
            reference_model: {natural_frequency: 0.2, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}           # hold the initial end-effector attitude
              - {t: 60.0, rpy_deg: [0.0, 10.0, 10.0]}
              - {t: 120.0, rpy_deg: [0.0, -10.0, -5.0]}
      - - {type: base_attitude, axes: [pitch], gain: 0.3}
    weight: {type: joint_limits, rule: sarkar}
    controller:
      type: agsta
      beta: 80.0
      # Table 1 prints [0.01 e_3, 5 e_3, 10 e_(3+n)], 3 entries too many for 6 + n: we read 10 e_n.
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
