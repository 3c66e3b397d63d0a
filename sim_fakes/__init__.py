"""The simulated cell (``sim_fakes.world``) and the protocol-level fakes of every device, one subpackage per
device, mirroring ``drivers``. May import drivers.interfaces, perception and planning, never controller.
"""
