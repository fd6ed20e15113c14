"""tether_sim: simulation of a tethered subsatellite under aerodynamic forces.

The numerical core is `tether_sim.core` (no ROS); the ROS 2 node sits on top of it.
"""
