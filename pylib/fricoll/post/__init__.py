"""fricoll.post"""
