//! World, robot and sensor simulation: kinematics, odometry error, LIDAR ray casting.
