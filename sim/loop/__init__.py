"""The closed loop: plant side, controllers, the compiled backend, step size, the step cache
and the one simulate entry point.
"""
