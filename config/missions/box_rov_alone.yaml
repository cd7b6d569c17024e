# The example-robot-data vehicle alone (robots/examples/box_rov_so100: a box-hull ROV with 8
# thrusters and the SO-100 arm): its gripper visits three poses while the hull stays level; a
# PID dynamic controller (gains from tools/tune_pid.py). No cooperation.
name: box_rov_alone
description: The box ROV with the SO-100 arm alone, end-effector pose set-points, PID control

simulation:
  dt: 0.001              # [s]
  duration: 120.0        # [s]
  integrator: euler
  log_every: 10          # 100 Hz

environment:
  water_density: 1025.0  # [kg/m^3]
  current: [0.0, 0.0, 0.0]

robots:
  rov:
    path: ../../robots/examples/box_rov_so100
    initial:
      rpy_deg: [0.0, 0.0, 0.0]
      joints_deg: [0.0, 90.0, -90.0, 0.0, 0.0, 0.0]
      base_position: [0.0, 0.0, 2.0]
    tasks:                    # priority order, highest first
      # the gripper joint opens the jaw: held where it is, first, so the others place the grasp point
      - - {type: joint_posture, name: gripper_hold, joints: [gripper], gain: 1.0}
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
          position:             # NED [m] of the grasp point
            reference_model: {natural_frequency: 0.3, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}
              - {t: 5.0, target: [0.85, 0.0, 2.2]}
              - {t: 40.0, target: [0.85, 0.3, 2.4]}
              - {t: 80.0, initial: true}
          orientation:
            reference_model: {natural_frequency: 0.3, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}
              - {t: 40.0, rpy_deg: [0.0, 10.0, 15.0]}
              - {t: 80.0, initial: true}
      - - {type: base_attitude, axes: [roll, pitch], gain: 1.0}
      - - type: joint_posture             # the arm's mid-range, where nothing else asks
          joints: [shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll]
          gain: 0.2
          target_deg: [0.0, 90.0, -90.0, 0.0, 0.0]
    weight: {type: joint_limits, rule: smooth}
    controller:
      # python tools/tune_pid.py config/missions/box_rov_alone.yaml --base-bandwidth 5 --joint-bandwidth 15
      # (K_p = M_ii w^2, K_d = 2 M_ii w, K_i = K_p w / 10; docs/control.md). Tried on this mission:
      # (2, 4) rad/s left 16 mm and 2.3 deg of end-effector error after 10 s, (3, 8) 8.5 mm and
      # 1.2 deg, (5, 15) 3.5 mm and 0.45 deg with 6.6 N of the thrusters' 40 N at the most.
      type: pid
      K_p: [5111, 6359, 7517, 161.6, 364.1, 341.5, 4.634, 5.776, 3.126, 0.3824, 0.01582, 0.007034]
      K_i: [2555, 3180, 3759, 80.78, 182.1, 170.8, 6.952, 8.663, 4.688, 0.5736, 0.02373, 0.01055]
      K_d: [2044, 2544, 3007, 64.63, 145.6, 136.6, 0.6179, 0.7701, 0.4167, 0.05098, 0.002109, 0.0009379]
