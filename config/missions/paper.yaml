# The simulation study of Iversflaten, Haraldsen and Pettersen (2022), section 6.
# Every number of the study lives here; the code holds none.
name: paper
description: Phoenix and Eelume cooperating through an operation point and a virtual line (section 6)

simulation:
  dt: 0.001              # [s] fixed step, as in the paper (Matlab ODE1)
  duration: 180.0        # [s]
  integrator: euler      # the paper's ODE1; rk4 is selectable
  log_every: 10          # log one sample every 10 steps (100 Hz)

environment:
  water_density: 1025.0  # [kg/m^3]; must match the robots' descriptions
  current: [0.0, 0.0, 0.0]   # [m/s] NED, constant (none in the paper)

# Operation point P = (p_e^phoenix + p_e^eelume)/2 and virtual line L = p_e^phoenix - p_e^eelume
# (eq. 3-4). L_d points along line_direction (normalised): (1, 0, 1) puts Phoenix's end effector
# ahead of and below Eelume's, and makes L_x and L_z coincide as in the paper's Figure 1.
cooperation:
  type: operation_point_virtual_line
  robots: [phoenix, eelume]
  gain_P: [0.5, 0.5, 0.5]     # [1/s] equal to the position part of K_a (section 6.3)
  gain_L: [0.5, 0.5, 0.5]     # [1/s]
  line_direction: [1.0, 0.0, 1.0]
  # On rho_d = [P_d; L_d]; not given in the paper. Each set-point change is a trapezoidal transfer
  # (docs/control.md, "Reference models"): it ends 44.5 s after the change, before the
  # next event, with 12 s to speed up and 12 s to slow down. Phoenix's error grows with the square
  # of the transfer speed (the roll Munk moment of its hull, (Y_vdot - Z_wdot) v w) and its sway
  # surface with the acceleration (the force of 9 650 kg with added mass): the third-order model at
  # 0.1 rad/s kept the error at 5 mm but never settled (P_d 96 cm short at 60 s); at 0.25 rad/s it
  # settles and the error is 25 mm. With this transfer the peak speed is 1.37 |step| / 44.5 s. The
  # ramps are jerk-limited S-curves with 3-s jerk phases (a quarter of the ramp): their peak
  # acceleration is 4/3 of the ramp's mean against the smoothstep ramp's 1.875, at a lower peak jerk.
  reference_model: {type: trapezoidal, duration: 44.5, ramp: 12.0, jerk_time: 3.0}
  schedule:                   # set-points (section 6.2)
    - {t: 0.0, P: [0.0, 0.0, 0.0], L_length: 2.0}
    - {t: 15.0, P: [5.0, 2.0, 1.0], L_length: 5.0}
    - {t: 120.0, L_length: 1.0}

# The same AGSTA structure and Table 1 gains for both robots; K_p, K_o, K_theta (eq. 31) are not
# given in the paper: K_o = 1 is the paper's (33b). K_p = K_theta = 3 for both robots: the
# base-position error decays at K_p (33a). With K_p = 1 Phoenix's initial transient still leaves
# 6.7 mm at t = 10 s (3.8 mm with 3); 3 to 8 change its error during the transfers by less than
# 0.1 mm. Eelume's Table-1 integral is weak on its linear DOF (lambda 0.01), so during the
# transfers the position weight carries its head's error: over the 5-m transfer 0.47 mm RMS with
# K_p = 1 (L then peaks at 6.01 mm), 0.20 mm with 3 (docs/paper-reproduction.md).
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
  K_p: 3.0
  K_o: 1.0
  K_theta: 3.0

robots:
  phoenix:
    path: ../../robots/phoenix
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
    path: ../../robots/eelume
    # Heading north (yaw 0): tail (base) south, head toward Phoenix's end effector; joints
    # slightly bent away from the straight (kinematically singular for roll-about-axis) chain.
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
      K_p: 3.0
      K_o: 1.0
      K_theta: 3.0
