"""MOMA's arm: a vertical lift carrying a Kinova J2s6s200 with the rules' parallel-jaw gripper.

`kinematics` holds the arm as plain data (limits, the rest configuration, forward kinematics,
numpy only); `model` builds its MuJoCo bodies on the robot's base and a standalone world for
tests and studies. IK and motion planning build on both; `motion` binds them to a house scene
for the World, which uses the arm when `WorldConfig.robot_kind` is "moma" (the free hand stays the default).
"""
