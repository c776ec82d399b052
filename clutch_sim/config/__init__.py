"""Parameters: the schema of every parameter (default, unit, range, when a change takes
effect), their validation, and reading ROS 2 parameters files. The lowest layer: imports
nothing else of clutch_sim."""
