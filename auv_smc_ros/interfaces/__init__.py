"""
ROS 2 interface packages without a wheel on PyPI, built from their definitions (``build``).

``definitions/`` holds the Jazzy definitions of tf2_msgs, the part of nav2_msgs the Nav2
actions use, bond and the part of geographic_msgs the geodetic goals use;
:mod:`auv_smc_ros.interfaces.build` builds them with colcon into a cached install tree
(``python -m auv_smc_ros interfaces build``).
"""
