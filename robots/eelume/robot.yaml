# Eelume: articulated intervention AUV of the paper (section 6.1), 5 links, 4 joints, 6 thrusters.
# Link data: shared/reference/eelume.md. Slender-cylinder added mass and strip-theory drag per link,
# all derived from the URDF cylinders (radius 0.085 m).
name: eelume
description: Eelume-like AIAUV, links y-z-y-z, base = link1 (tail), end effector = head tip
urdf: eelume.urdf
base_link: link1
end_effector: ee
environment:
  water_density: 1025.0
  gravity: 9.81

# The same hydrodynamic model for every link; volumes from the prototype table.
links:
  link1: &eel
    volume: 0.0143
    added_mass: slender_cylinder
    damping:
      cross_flow: {cd: 1.0, strips: 8}       # dF = -(rho/2) Cd 2r v_n |v_n| dx
      axial: {cd: 0.15}                      # on the frontal area pi r^2
      linear: {diagonal: [2.0, 5.0, 5.0, 0.2, 0.5, 0.5]}   # skin friction at low speed
  link2: {<<: *eel, volume: 0.0127}
  link3: {<<: *eel, volume: 0.0098}
  link4: {<<: *eel, volume: 0.0127}
  link5: {<<: *eel, volume: 0.0078}

# Joint actuators (17 Nm): geared motors, reflected rotor inertia (ratio^2 x J_rotor, about
# 100^2 x 1e-4 kg m^2) on each joint, Pinocchio's armature.
joints:
  joint1: {armature: 1.0}        # [kg m^2]
  joint2: {armature: 1.0}
  joint3: {armature: 1.0}
  joint4: {armature: 1.0}

# Thrusters (60 N), distributed along the links as in NTNU's AIAUV model (shared/reference/eelume.md:
# sway tunnels on the mid modules, heave on module 4), read with the paper's six: one surge
# thruster at the stern; sway tunnels on link2 and link4, 1.3 m apart (yaw); a heave tunnel on the
# base link and a pair of heave pods side by side on link4, 0.12 m either side of the centre line
# (pitch from the 1.9-m spacing, roll from the pods). Each of yaw, pitch and roll thus has a pair
# of its own with a long lever: along the paper mission a pure moment with |u| <= 60 N reaches
# 52 Nm in yaw, 92 Nm in pitch and 14 Nm in roll, where the surge and sway pairs on the base link
# of the earlier layout gave 12, 61 and 7 Nm (docs/physics.md). B_E depends on the joints; the
# condition number of its base rows is 17.8 at neutral and at most 26.5 on a 5^4 grid over
# +-65 deg (`python tools/eelume_layouts.py --run paper` prints these figures).
thrusters:
  - {name: stern, link: link1, position: [-0.25, 0.0, 0.0], axis: [1, 0, 0], max_force: 60}
  - {name: sway_2, link: link2, position: [0.24, 0.0, 0.0], axis: [0, 1, 0], max_force: 60}
  - {name: sway_4, link: link4, position: [0.35, 0.0, 0.0], axis: [0, 1, 0], max_force: 60}
  - {name: heave_1, link: link1, position: [0.0, 0.0, 0.0], axis: [0, 0, 1], max_force: 60}
  - {name: heave_4_port, link: link4, position: [0.24, -0.12, 0.0], axis: [0, 0, 1], max_force: 60}
  - {name: heave_4_stbd, link: link4, position: [0.24, 0.12, 0.0], axis: [0, 0, 1], max_force: 60}
