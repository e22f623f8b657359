"""fricoll.base"""
