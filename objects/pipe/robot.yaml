# A sealed 2-m pipe, 0.2 m in diameter: the payload of config/missions/transport.yaml (issue
# "Cooperative transport"). An object's description is a robot's without actuators
# (docs/transport.md): the URDF gives the rigid body and its grasp frames, this file its water.
#
# Mass budget:
#   displaced volume  V = pi 0.1^2 2.0 = 0.06283 m^3 (the URDF cylinder)
#   buoyancy          rho V = 1025 * 0.06283 = 64.40 kg
#   mass              65.0 kg (URDF): 0.6 kg (5.9 N) heavier than the water it displaces, a
#                     trimmed payload: Eelume's 17 N m joints limit the moment its head can hold.
name: pipe
description: sealed pipe, 2 m long, 0.2 m diameter, 65 kg, grasp frames for Phoenix and Eelume
urdf: pipe.urdf
base_link: pipe
environment:
  water_density: 1025.0
  gravity: 9.81

links:
  pipe:
    volume: geometry                    # from the URDF cylinder
    added_mass: slender_cylinder        # strip theory, dimensions from the URDF cylinder
    damping:
      cross_flow: {cd: 1.0, strips: 8}  # dF = -(rho/2) Cd 2r v_n |v_n| dx (circular cylinder)
      axial: {cd: 0.15}                 # on the end area pi r^2
      linear: {diagonal: [2.0, 5.0, 5.0, 0.2, 0.5, 0.5]}  # skin friction at low speed
