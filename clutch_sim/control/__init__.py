"""An example closed-loop engagement controller: the controller, not the plant.

It sees what a controller on a rig sees (time and the two shaft speeds) and answers a normal
force command (`engagement`), or, through a hydraulic actuator, a pressure command
(`actuator_engagement`, with its own model of the actuator in `hydraulic_model` and the
kiss point learning of `kiss_point`); it imports nothing of the other clutch_sim layers, so
what it knows of the plant is only its own settings and what it has learnt.
"""
