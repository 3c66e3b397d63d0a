"""Baseline registration methods, run through the same ``register`` entry point.

Every baseline starts from the same pose as S-TIQF gets (the scene as given) plus
a centroid alignment, which only helps them: local methods would otherwise start
metres away. Scale is estimated by none of them (they return ones).
"""
