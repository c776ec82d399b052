"""Cone clutch plant model: pure Python and numpy, no ROS imports.

The Simscape Driveline Cone Clutch semantics between two shaft inertias, with
parameters, validation, scenarios and a headless runner.
"""

__version__ = "0.1.0"
