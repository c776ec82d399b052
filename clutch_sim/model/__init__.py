"""The physics and nothing else: the cone clutch between two shaft inertias, its friction
tables, geometry, shift linkage, mode decisions and faults, stepped at a fixed rate. Imports
only clutch_sim.config."""
