"""exogait: predictive forward-dynamics simulation of a human wearing an exoskeleton."""

__version__ = "0.1.0"
