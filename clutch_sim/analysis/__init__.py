"""What a recorded run says: reading it back from its bag, re-simulating it, its summary,
review and figure. The top layer of clutch_sim: may import every other one."""
