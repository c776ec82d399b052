"""Running the model: a session ticked a publish period at a time, commands and their
health, scenarios, the headless runner, loop health, the output signals, CSV output and the
names a recording uses. Imports clutch_sim.config and clutch_sim.model."""
