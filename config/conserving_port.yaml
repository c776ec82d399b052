# Conserving-port shift linkage: the command is the shift force on a linkage body that
# presses on the ring after the ring-hub clearance; the ring stop force is the normal force.
/**:
  ros__parameters:
    geometry:
      shift_linkage_control: conserving_port
    shift_linkage:
      mass: 0.5                  # [kg]
      clearance: 0.002           # [m] travel before the ring is met
      stop_stiffness: 1.0e6      # [N/m]
      stop_damping: 1.0e3        # [N*s/m]
      back_stop: true            # hard stop at the disengaged rest position
      viscous_friction: 100.0    # [N*s/m]
      disengage_direction: negative   # positive shift force engages
