# PA10-7C robot model: presets and dynamic parameter sets.
#
# Source of every value: ../shared/spec/pa10_model.md (sections 1.2, 5, 6, 7.2). Units are SI
# (m, rad, rad/s, N·m, kg, kg·m²); angle limits are given in degrees here only because the sources
# give them so, and are converted on load. Load with pa10_kinematics.load_model(preset, **overrides).
#
# Joint order everywhere: S1 S2 S3 E1 E2 W1 W2 (ROS names pa10_s1 ... pa10_w2).

defaults: &pa10_defaults
  joint_names: [pa10_s1, pa10_s2, pa10_s3, pa10_e1, pa10_e2, pa10_w1, pa10_w2]
  base_frame: pa10_base_link
  flange_frame: pa10_flange
  gravity: [0.0, 0.0, -9.81]  # [m/s²], base frame
  # Joint position limits [deg] (Choreonoid / OpenRAVE / AUROBOT models; to be confirmed on the arm).
  position_limits_deg: [177.0, 91.0, 174.0, 137.0, 255.0, 165.0, 255.0]
  # Maximum joint speeds [rad/s] (MHI figures quoted in public models).
  velocity_limits: [1.0, 1.0, 2.0, 2.0, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  # Joint torque limits [N·m] (INRIA PA10-7CE simulation model).
  effort_limits: [158.0, 158.0, 68.0, 68.0, 17.0, 17.0, 17.0]
  # Rated motor torques [N·m] (ARCNET torque scaling: 4096 counts = 100 % rated).
  rated_motor_torques: [4.64, 4.64, 2.0, 2.0, 0.29, 0.29, 0.29]
  # Jerk-limited motion defaults: acceleration = velocity_limit * accel_time_factor etc. are not
  # guessed; explicit per-joint values, chosen so a full-speed stop takes 0.5 s (S1..E1) and 0.25 s
  # (wrist).
  acceleration_limits: [2.0, 2.0, 4.0, 4.0, 25.0, 25.0, 25.0]  # [rad/s²]
  jerk_limits: [20.0, 20.0, 40.0, 40.0, 250.0, 250.0, 250.0]  # [rad/s³]
  # A bent pose away from every singularity (home q = 0 has Jacobian rank 3): [0, 30°, 0, 60°, 0, 90°, 0].
  ready_pose_deg: [0.0, 30.0, 0.0, 60.0, 0.0, 90.0, 0.0]
  # Fixed transform flange -> tool centre point: [x, y, z] m and quaternion [x, y, z, w].
  tool_offset: {xyz: [0.0, 0.0, 0.0], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}
  dynamics: thesis

presets:
  pa10_7c:
    <<: *pa10_defaults
    description: >-
      PA10-7C(E) lengths of the INRIA HuMAnS PA10-7CE model, LAAS Jido pa10Const.h and OpenBionics.
    lengths: {d_bs: 0.317, d_se: 0.450, d_ew: 0.480, d_wf: 0.070}  # [m]
  pa10_choreonoid:
    <<: *pa10_defaults
    description: Lengths of Choreonoid PA10.body, OpenRAVE, ARTE and MBDyn.
    lengths: {d_bs: 0.315, d_se: 0.450, d_ew: 0.500, d_wf: 0.080}  # [m]

# Dynamic parameter sets. Centres of mass are in the standard-DH link frames i of
# pa10_model.md 1.1 [m]; inertia about the centre of mass is I_perp (1 - u uᵀ) + I_par u uᵀ with u
# the link's own joint axis (z of DH frame i-1) [kg·m²].
dynamic_parameter_sets:
  thesis:
    provenance: >-
      Thesis Appendix B (Prompetch 2007), taken there from Pholsiri, UT Austin PhD thesis (2004);
      the INRIA PA10-7CE model carries the same masses. Centres of mass restated physically in
      pa10_model.md 7.2.
    warnings:
      - >-
        Link 1 violates the triangle inequality (Ixx + Iyy < Izz); no rigid body has this tensor.
        Its I_par acts only about S1, so it equals link inertia plus S1 rotor inertia: consumers that
        reject invalid tensors (URDF for Gazebo or MuJoCo) get I_par = 0.0531 plus an S1 armature of
        0.497464 kg·m², which gives identical dynamics.
      - Links 3 and 4 have identical inertia tensors despite different masses (probably a copy error).
    masses: [9.22, 4.51, 5.64, 2.04, 2.61, 2.07, 1.05]  # [kg]
    com:  # [m], DH frame i
      - [0.0, 0.010, 0.0]
      - [0.0, 0.0, 0.200]
      - [0.0, 0.035, 0.0]
      - [0.0, 0.0, 0.115]
      - [0.0, 0.084, 0.0]
      - [0.0, 0.0, 0.042]
      - [0.0, 0.0, 0.022]
    inertia_perp: [0.122706, 0.055035, 0.008124, 0.008124, 0.002546007, 0.002977, 0.0005294]
    inertia_par: [0.550564, 0.018144, 0.00572413, 0.00572413, 0.002747347, 0.001141, 0.0004]
    # Physically valid export of link 1 (same dynamics): I_par 0.0531 + S1 armature.
    valid_export: {link: 1, inertia_par: 0.0531, armature: 0.497464}
