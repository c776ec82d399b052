"""Cone clutch plant simulator core: plain Python, no ROS imports.

The Simscape Driveline Cone Clutch semantics between two shaft inertias. Layers, each
importing only the ones before it: ``config`` (parameters) -> ``model`` (the physics) ->
``run`` (sessions, scenarios, the headless runner) -> ``bag`` (rosbag2 MCAP storage) ->
``analysis`` (recorded runs, re-simulation, review). ``sim_time`` is below them all.
"""

__version__ = "0.1.0"
