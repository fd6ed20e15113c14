"""The message contract between the tethersim nodes (the sensor_msgs_py pattern).

`names` holds every topic and service name; nothing else in the suite spells one.
"""
