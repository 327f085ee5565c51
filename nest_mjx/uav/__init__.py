"""The quadrotor, its flight controller and gimbal (coming: the UAV issue; see ../shared/DESIGN.md "UAV landing")."""
