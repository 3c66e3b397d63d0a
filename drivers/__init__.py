"""Hardware I/O behind the small interfaces of ``drivers.interfaces``; one subpackage per device family.

No algorithms here, and no imports of controller, perception or sim_fakes (tests/test_import_rules.py).
"""
