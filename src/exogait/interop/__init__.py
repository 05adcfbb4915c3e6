"""exogait.interop: OpenSim export and experimental-data comparison."""
