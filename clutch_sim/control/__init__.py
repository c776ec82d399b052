"""An example closed-loop engagement controller: the controller, not the plant.

It sees what a controller on a rig sees (time and the two shaft speeds) and answers a normal
force command; it imports nothing of the other clutch_sim layers, so what it knows of the
plant is only its own settings (`engagement.EngagementSettings`).
"""
