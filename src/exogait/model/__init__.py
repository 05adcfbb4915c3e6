"""exogait.model"""
