"""exogait.muscle"""
