"""fricoll.solvers"""
