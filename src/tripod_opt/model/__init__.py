"""The robot: the Pinocchio model of the URDF on a planar base (`robot`) and the closed-form leg kinematics
of the paper's eq. 1–3 (`kinematics`). Depends on nothing else in the package."""
