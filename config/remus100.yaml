# REMUS 100 horizontal-plane model, eqs. (1)-(2) of Elmokadem, Zribi and Youcef-Toumi (2019).
#
# Table 1 of the paper is missing from our copy (PAPER_NOTES erratum 2); this set replaces it:
#   m, Iz and the added-mass terms X_udot, Y_vdot, N_rdot: T. Prestero, "Verification of a
#     six-degree of freedom simulation model for the REMUS autonomous underwater vehicle",
#     MSc thesis, MIT/WHOI, 2001 (REMUS 100).
#   Linear damping X_u, Y_v, N_r: linear coefficients of R. Hall and S. Anstee, DSTO-TR-2576
#     (2011), evaluated at the REMUS cruise speed of 1.5 m/s.
#   Vehicle length 1.6 m.
# Units: kg, kg m^2, kg/s, kg m^2/s, m. Signs follow SNAME: added mass and damping negative.
#
# A standard ROS 2 parameter file: `--ros-args --params-file remus100.yaml` gives the simulator
# (true plant) and the controller (nominal model) the same vehicle.* parameters; the offline core
# reads the same file.
/**:
  ros__parameters:
    vehicle:
      m: 30.48          # mass [kg]
      Iz: 3.45          # yaw moment of inertia [kg m^2]
      X_udot: -0.93     # surge added mass [kg]
      Y_vdot: -35.5     # sway added mass [kg]
      N_rdot: -4.88     # yaw added inertia [kg m^2]
      X_u: -8.81        # linear surge damping [kg/s]
      Y_v: -65.5        # linear sway damping [kg/s]
      N_r: -6.74        # linear yaw damping [kg m^2/s]
      length: 1.6       # [m]
