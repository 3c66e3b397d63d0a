"""The cell's base layer: the error hierarchy and rigid-transform helpers.

Every other package may import ``core``; ``core`` imports nothing of the cell.
"""
