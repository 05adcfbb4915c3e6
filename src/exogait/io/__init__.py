"""exogait.io"""
