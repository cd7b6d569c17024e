# A controller plugin (examples/plugins/pd.py): Eelume alone moves its end effector 0.2 m north
# and 0.1 m down under a PD law. See docs/extending.md.
name: plugin_controller
plugins: [plugins/pd.py]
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
      - - type: end_effector_configuration
          gain: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
          position:
            reference_model: {natural_frequency: 0.5, damping: 1.0}
            schedule:
              - {t: 0.0, initial: true}
              - {t: 2.0, target: [0.2, 0.0, 0.1]}
      - - {type: base_attitude, axes: [pitch], gain: 0.3}
    weight: {type: joint_limits, rule: sarkar}
    controller:
      type: pd            # the plugin's type
      # M_ii(theta_0) omega^2 and 2 M_ii omega with omega = 1 rad/s (base) and 2 rad/s (joints)
      K_p: [67.0, 125.0, 125.0, 4.8, 242.0, 241.0, 660.0, 280.0, 56.0, 7.1]
      K_d: [134.0, 250.0, 250.0, 9.6, 484.0, 482.0, 660.0, 280.0, 56.0, 7.1]
