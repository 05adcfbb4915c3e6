"""exogait.optimize: two-step CMA-ES of the reflex parameters."""
