"""MuJoCo simulation of the right iCub hand (core: no ROS)."""
