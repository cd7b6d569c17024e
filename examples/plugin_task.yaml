# A task plugin (examples/plugins/ee_depth.py): Eelume alone lowers its end effector by 0.3 m
# while it holds its base's north and east position and its pitch. See docs/extending.md.
name: plugin_task
plugins: [plugins/ee_depth.py]
simulation: {dt: 0.001, duration: 30.0, integrator: euler, log_every: 10}
environment: {water_density: 1025.0, current: [0.0, 0.0, 0.0]}
robots:
  eelume:
    path: ../robots/eelume
    initial:
      rpy_deg: [0.0, 0.0, 0.0]
      joints_deg: [10.0, 10.0, -10.0, -10.0]
      end_effector_position: [0.0, 0.0, 0.0]
    tasks:
      - - {type: ee_depth, gain: 0.5, depth: 0.3}          # the plugin's type; NED z, so +0.3 m is down
      - - {type: base_position, axes: [north, east], gain: 0.5}
      - - {type: base_attitude, axes: [pitch], gain: 0.3}
    weight: {type: joint_limits, rule: sarkar}
    controller: &agsta_eelume   # the paper's Table 1 gains for Eelume (config/missions/paper.yaml)
      type: agsta
      beta: 80.0
      lambda: [0.01, 0.01, 0.01, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0, 10.0]
      gamma1: 1.0
      omega1: 2.0
      gamma2: [4.0e-10, 4.0e-10, 4.0e-10, 8.0e-9, 8.0e-9, 8.0e-9, 4.0e-10, 4.0e-10, 4.0e-10, 4.0e-10]
      omega2: 2.0
      alpha_m: [5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-3, 5.0e-6, 5.0e-6, 5.0e-6, 5.0e-6]
      k1_initial: 1.0
