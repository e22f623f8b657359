"""fricoll.core"""
