"""exogait.dynamics"""
