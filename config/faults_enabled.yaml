# Faults enabled: the fault fires only on request (the node's ~/trigger_fault, a scenario's
# trigger_fault event); from then until ~/reset_fault the clutch cannot unlock.
# For config/scenarios/fault_cannot_unlock.yaml.
/**:
  ros__parameters:
    faults:
      enabled: true
      behavior: cannot_unlock    # (cannot_transmit_power | cannot_unlock)
      trigger: external          # (time | temperature | external)
