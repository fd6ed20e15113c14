"""tether_analysis: stability analysis and spectra of the tether model, and the `tether` command line.

The numerical core is `tether_analysis.core` (no ROS).
"""
