"""exogait.analysis: gait events, cycles and metrics."""
