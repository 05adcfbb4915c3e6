"""exogait.control"""
